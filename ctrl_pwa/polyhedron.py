"""Polyhedral sets {x : E x >= f}, the regions X_1^i and X_2^j of the paper.

The paper writes every region as X = {x : E x >= f} (eq. (PWA_concrete) and
(PWA_abstraction)); `Polyhedron` keeps exactly that convention.
"""

import numpy as np
from scipy.optimize import linprog

from .errors import DimensionError, ModelError, RegionError
from .tolerances import CONTAINS_RTOL, INTERIOR_RTOL

__all__ = ["Polyhedron"]


def _as_finite(name, value, ndim):
    arr = np.array(value, dtype=float)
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
    eq. (PWA_concrete)).

    Parameters
    ----------
    E : array_like, shape (b, n)
        Constraint matrix. A polyhedron with no rows (b = 0) is R^n and
        needs ``dim``.
    f : array_like, shape (b,)
        Right-hand side.
    dim : int, optional
        State dimension n, required only when ``E`` has no rows.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> X = cp.Polyhedron([[1, 0], [-1, 0]], [0, -1])   # 0 <= x_0 <= 1
    >>> bool(X.contains([0.5, 3.0])), bool(X.contains([2.0, 0.0]))
    (True, False)
    >>> X.is_cone
    False
    """

    def __init__(self, E, f, dim=None):
        E = np.array(E, dtype=float)
        if E.size == 0:
            if dim is None:
                if E.ndim == 2:
                    dim = E.shape[1]
                else:
                    raise DimensionError(
                        "Polyhedron with no constraints needs dim=n.")
            E = np.zeros((0, int(dim)))
        E = _as_finite("E", E, 2)
        f = _as_finite("f", f, 1) if np.size(f) else np.zeros(0)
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
        """State dimension n."""
        return self.E.shape[1]

    @property
    def nconstraints(self):
        """Number of rows b of E."""
        return self.E.shape[0]

    @property
    def is_cone(self):
        """True when every f_k == 0, i.e. the paper's index set I_0."""
        return bool(np.all(self.f == 0))

    @classmethod
    def universe(cls, dim):
        """The whole space R^dim (a polyhedron with no constraints)."""
        return cls(np.zeros((0, dim)), np.zeros(0), dim=dim)

    def __repr__(self):
        return (f"Polyhedron(dim={self.dim}, constraints="
                f"{self.nconstraints}{', cone' if self.is_cone else ''})")

    # -- membership -------------------------------------------------------
    def slack(self, x):
        """Constraint values E x - f (>= 0 inside), shape (b,) or (N, b)."""
        x = np.asarray(x, dtype=float)
        if x.shape[-1] != self.dim:
            raise DimensionError(
                f"point has {x.shape[-1]} entries, polyhedron lives in "
                f"R^{self.dim}.")
        return x @ self.E.T - self.f

    def _scale(self, x):
        x = np.asarray(x, dtype=float)
        xn = np.linalg.norm(x, axis=-1)
        return np.maximum(np.maximum(1.0, np.abs(self.f)),
                          np.multiply.outer(xn, self._row_norms))

    def contains(self, x, tol=CONTAINS_RTOL):
        """Whether ``x`` (shape (n,) or (N, n)) satisfies E x >= f.

        A row k may be violated by ``tol * max(1, |f_k|, ||E_k|| ||x||)``
        (a relative tolerance, `ctrl_pwa.tolerances.CONTAINS_RTOL`).
        """
        s = self.slack(x)
        return np.all(s >= -tol * self._scale(x), axis=-1)

    def active(self, x, tol=CONTAINS_RTOL):
        """Boolean mask of the rows that hold with equality at ``x``."""
        s = self.slack(x)
        return np.abs(s) <= tol * self._scale(x)

    # -- LP based queries -------------------------------------------------
    def chebyshev_center(self, max_radius=None):
        """Centre and radius of the largest inscribed Euclidean ball.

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
            ``-inf`` for an empty set.
        """
        n = self.dim
        if self.nconstraints == 0:
            return np.zeros(n), np.inf
        cap = 1.0 if max_radius is None else float(max_radius)
        c = np.zeros(n + 1)
        c[-1] = -1.0
        A_ub = np.hstack([-self.E, self._row_norms[:, None]])
        b_ub = -self.f
        bounds = [(None, None)] * n + [(None, cap)]
        res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds,
                      method="highs")
        if res.status == 2:
            return None, -np.inf
        if res.status != 0:
            raise RegionError(f"Chebyshev LP failed: {res.message}")
        x, r = res.x[:n], res.x[-1]
        if max_radius is None and r >= cap * (1 - 1e-12):
            # Test whether the radius is really unbounded.
            res2 = linprog(c, A_ub=A_ub, b_ub=b_ub,
                           bounds=[(None, None)] * n + [(None, None)],
                           method="highs")
            if res2.status == 3:
                return x, np.inf
            if res2.status == 0:
                return res2.x[:n], float(res2.x[-1])
        return x, float(r)

    def is_empty(self):
        """True when no x satisfies E x >= f (LP feasibility)."""
        center, r = self.chebyshev_center()
        return center is None or r < 0 and not self.contains(center)

    def has_interior(self, tol=INTERIOR_RTOL):
        """True when the Chebyshev radius exceeds
        ``tol * max(1, ||centre||)`` (`~ctrl_pwa.tolerances.INTERIOR_RTOL`)."""
        center, r = self.chebyshev_center()
        if center is None:
            return False
        return bool(r > tol * max(1.0, float(np.linalg.norm(center))))

    def intersect(self, other):
        """Intersection with another `Polyhedron` (rows stacked)."""
        if not isinstance(other, Polyhedron):
            raise TypeError("intersect expects a Polyhedron")
        if other.dim != self.dim:
            raise DimensionError(
                f"cannot intersect polyhedra in R^{self.dim} and "
                f"R^{other.dim}.")
        return Polyhedron(np.vstack([self.E, other.E]),
                          np.concatenate([self.f, other.f]), dim=self.dim)
