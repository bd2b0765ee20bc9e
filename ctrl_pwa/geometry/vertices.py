"""The vertices of a bounded polyhedron {x : E x >= f}, by enumeration of
its n-row subsets (or scipy's HalfspaceIntersection for many rows).

The numerical kernel of `Polyhedron.vertices` (which documents it) and the
point helpers of `Polyhedron.plot`.  Internal to ``ctrl_pwa.geometry``.
"""

import itertools
import math

import numpy as np

from ..config import get_default

__all__ = []

#: Largest number of n-row subsets that `Polyhedron.vertices` enumerates
#: before switching to scipy's HalfspaceIntersection (a count, not a
#: tolerance).
_MAX_VERTEX_SUBSETS = 200_000


def vertex_points(E, f, center, r, contains):
    """Vertices of {x : E x >= f} (rows of unit norm, bounded, Chebyshev
    centre ``center`` and radius ``r``): the solutions of the square n-row
    subsystems that ``contains``, without duplicates; counter-clockwise for
    n == 2, sorted for n == 1."""
    n = E.shape[1]
    b = E.shape[0]
    if b < n:
        return np.zeros((0, n))
    if math.comb(b, n) > _MAX_VERTEX_SUBSETS and r > 0:
        V = halfspace_vertices(E, f, center)
    else:
        V = []
        rank_rtol = get_default("polyhedron.vertex_rank_rtol")
        combos = itertools.combinations(range(b), n)
        while True:
            idx = np.array(list(itertools.islice(combos, 20000)),
                           dtype=int)
            if idx.size == 0:
                break
            M = E[idx]                      # (K, n, n)
            rhs = f[idx]                    # (K, n)
            sv = np.linalg.svd(M, compute_uv=False)
            ok = sv[:, -1] > rank_rtol * sv[:, 0]
            if not np.any(ok):
                continue
            sol = np.linalg.solve(M[ok], rhs[ok][..., None])[..., 0]
            V.append(sol[contains(sol)])
        V = np.vstack(V) if V else np.zeros((0, n))
    V = dedup(V)
    if n == 1:
        V = V[np.argsort(V[:, 0])]
    elif n == 2 and len(V) > 2:
        c = V.mean(axis=0)
        ang = np.arctan2(V[:, 1] - c[1], V[:, 0] - c[0])
        V = V[np.argsort(ang)]
        # start at the lexicographically smallest vertex
        k = int(np.lexsort((V[:, 1], V[:, 0]))[0])
        V = np.roll(V, -k, axis=0)
    return V


def dedup(V):
    """Remove points closer than defaults["polyhedron.vertex_dedup_rtol"] * max(1, ||v||)."""
    kept = []
    for v in V:
        tol = get_default("polyhedron.vertex_dedup_rtol") * max(1.0, float(np.linalg.norm(v)))
        if not any(np.linalg.norm(v - w) <= tol for w in kept):
            kept.append(v)
    return np.array(kept).reshape(-1, V.shape[1]) if kept \
        else np.zeros((0, V.shape[1]))


def order_along_line(pts):
    """Extreme points of (nearly) collinear points, as a 1- or 2-gon."""
    if len(pts) <= 1:
        return pts
    d = pts - pts.mean(axis=0)
    _, _, vt = np.linalg.svd(d)
    t = d @ vt[0]
    return pts[[int(np.argmin(t)), int(np.argmax(t))]]


def halfspace_vertices(E, f, center):
    """Vertices of {E x >= f} (bounded, interior point ``center``) by
    `scipy.spatial.HalfspaceIntersection`."""
    from scipy.spatial import HalfspaceIntersection
    # scipy form: A x + b <= 0  <=>  -E x + f <= 0
    hs = np.hstack([-E, f[:, None]])
    return HalfspaceIntersection(hs, np.asarray(center, dtype=float)
                                 ).intersections
