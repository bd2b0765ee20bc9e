"""The largest ball inside a polyhedron {x : E x >= f}: the Chebyshev
LP and, for products of orthogonal intervals, its closed form.

The numerical kernels of `Polyhedron.chebyshev_center` and
`Polyhedron.product_chebyshev` (which document them); they read the rows
E, f and their norms only.  Internal to ``ctrl_pwa.geometry``.
"""

import numpy as np
from scipy.optimize import linprog

from ..config import get_default
from ..errors import RegionError

__all__ = []


def chebyshev_lp(E, f, norms, max_radius, contains):
    """Centre and radius of the largest ball in {x : E x >= f} by the LP
    max r s.t. E_k x - norms_k r >= f_k (`Polyhedron.chebyshev_center`;
    ``contains(x)`` decides a lower-dimensional set)."""
    n = E.shape[1]
    if E.shape[0] == 0:
        return np.zeros(n), np.inf
    cap = 1.0 if max_radius is None else float(max_radius)
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_ub = np.hstack([-E, norms[:, None]])
    b_ub = -f
    bounds = [(None, None)] * n + [(None, cap)]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds,
                  method="highs")
    if res.status == 2:
        return None, -np.inf
    if res.status != 0:
        raise RegionError(f"Chebyshev LP failed: {res.message}")
    x, r = res.x[:n], float(res.x[-1])
    if r >= cap * (1 - get_default("polyhedron.radius_cap_rtol")):
        # Test whether the radius is really unbounded.
        res2 = linprog(c, A_ub=A_ub, b_ub=b_ub,
                       bounds=[(None, None)] * n + [(None, None)],
                       method="highs")
        if res2.status == 3:
            return x, np.inf
        if res2.status == 0 and max_radius is None:
            x, r = res2.x[:n], float(res2.x[-1])
    if r < 0:
        # No ball fits: the set is empty, unless the best point still
        # satisfies every row within CONTAINS_RTOL (lower-dimensional
        # set, radius 0 up to round-off).
        if not contains(x):
            return None, -np.inf
        r = 0.0
    return x, r


def product_ball(E, f, norms):
    """The Chebyshev ball in closed form when {x : E x >= f} is a product
    of intervals along orthogonal directions, else None
    (`Polyhedron.product_chebyshev`)."""
    k, n = E.shape
    if k == 0 or not np.all(norms > 0):
        return None
    U = E / norms[:, None]
    g = f / norms
    G = U @ U.T
    absG = np.abs(G)
    par = np.abs(1.0 - absG) <= 1e-12
    if not np.all(par | (absG <= 1e-12)):
        return None
    rep = np.argmax(par, axis=1)         # first row parallel to each row
    center = np.zeros(n)
    radius = np.inf
    groups = []
    for d in np.unique(rep):
        rows = np.flatnonzero(rep == d)
        sign = np.sign(G[rows, d])
        lo = np.max(g[rows[sign > 0]]) if np.any(sign > 0) else -np.inf
        hi = np.min(-g[rows[sign < 0]]) if np.any(sign < 0) else np.inf
        if np.isfinite(lo) and np.isfinite(hi):
            if hi - lo <= 1e-9 * max(1.0, abs(lo), abs(hi)):
                return None
            radius = min(radius, 0.5 * (hi - lo))
        groups.append((U[d], lo, hi))
    step = 1.0 if np.isinf(radius) else radius
    for u, lo, hi in groups:
        if np.isfinite(lo) and np.isfinite(hi):
            t = 0.5 * (lo + hi)
        elif np.isfinite(lo):
            t = lo + step
        else:
            t = hi - step
        center = center + t * u
    return center, float(radius)
