"""The cells of a box grid: the edges of the gridded coordinates, the
bounds of a cell and its box as a `Polyhedron` {x : E x >= f}.

The geometry of `GriddedPWASystem` and `pwa_from_nonlinear` (an extension
beyond the paper, which motivates PWA systems, paper eq. (1), as
approximations of nonlinear ones on a partition).  Internal to
``ctrl_pwa.geometry``'s users (no public names).
"""

import numpy as np

from ..errors import DimensionError, ModelError
from .polyhedron import Polyhedron

__all__ = []


def check_edges(edges, coords, n):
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


def cell_bounds(edges, cell, bounded):
    lo = np.array([e[k] for e, k in zip(edges, cell)])
    hi = np.array([e[k + 1] for e, k in zip(edges, cell)])
    if not bounded:
        for d, (e, k) in enumerate(zip(edges, cell)):
            if k == 0:
                lo[d] = -np.inf
            if k == e.size - 2:
                hi[d] = np.inf
    return lo, hi


def cell_box(edges, coords, cell, n, bounded):
    lo, hi = cell_bounds(edges, cell, bounded)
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
