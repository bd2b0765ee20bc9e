"""The sets of a planning task in output space (an extension beyond the
paper; docs page "Planning with a guarantee"): a target or obstacle as a
`Polyhedron` or a disc, the polyhedron that contains an obstacle, the
workspace box and its free cells (one outer half-space per obstacle
facet), and the adjacency of the abstraction's regions.
"""

import itertools
from dataclasses import dataclass

import numpy as np

from ...errors import DimensionError, ModelError
from ...geometry.polyhedron import Polyhedron
from ...geometry.rows import unit_rows

__all__ = []


@dataclass
class Disc:
    center: np.ndarray
    radius: float


def as_set(obj, k, what):
    """A `Polyhedron` of dimension k, or a disc ``(center, radius)``."""
    if isinstance(obj, Polyhedron):
        if obj.dim != k:
            raise DimensionError(
                f"{what} is a Polyhedron of dimension {obj.dim}, but the "
                f"outputs have {k} entries; give it in output space.")
        return obj
    try:
        center, radius = obj
        center = np.asarray(center, dtype=float).reshape(-1)
        radius = float(radius)
    except (TypeError, ValueError):
        raise ModelError(
            f"{what} must be a Polyhedron in output space or a disc "
            f"(center, radius), got {obj!r}.") from None
    if center.shape != (k,):
        raise DimensionError(f"{what} has a centre with {center.size} "
                             f"entries, expected {k} (output space).")
    if not (np.all(np.isfinite(center)) and np.isfinite(radius)
            and radius > 0):
        raise ModelError(f"{what} needs a finite centre and a radius > 0, "
                         f"got radius {radius!r}.")
    return Disc(center, radius)


def obstacle_hull(obs, sides, what):
    """Normalised rows (E, f) of a polyhedron {E y >= f} containing the
    obstacle: the obstacle itself, or a regular polygon circumscribing a
    disc (its apothem is the radius, so the disc is inside)."""
    if isinstance(obs, Polyhedron):
        return unit_rows(obs.E, obs.f)
    if obs.center.size != 2:
        raise ModelError(
            f"{what}: disc obstacles are supported in 2-D output spaces; "
            "give a Polyhedron for other dimensions.")
    th = 2 * np.pi * np.arange(sides) / sides
    N = np.column_stack([np.cos(th), np.sin(th)])
    # obstacle polygon: n_s . (y - c) <= r  <=>  -n_s y >= -(r + n_s c)
    return -N, -(obs.radius + N @ obs.center)


def workspace(bounds, points, k):
    if bounds is not None:
        b = np.asarray(bounds, dtype=float)
        if b.shape != (k, 2) or np.any(b[:, 1] <= b[:, 0]):
            raise ModelError(f"bounds must be ((lo, hi),) * {k} with lo < hi, "
                             f"got {bounds!r}.")
        lo, hi = b[:, 0], b[:, 1]
    else:
        P = np.array(points)
        lo, hi = P.min(axis=0), P.max(axis=0)
        pad = max(1.0, 0.5 * float(np.max(hi - lo)))
        lo, hi = lo - pad, hi + pad
    E = np.vstack([np.eye(k), -np.eye(k)])
    return E, np.concatenate([lo, -hi]), (lo, hi)


def free_cells(hulls, box):
    """Free cells: one outer half-space per obstacle, intersected with the
    workspace box.  Cell c is (obstacle rows E, f; box rows E, f, choice)."""
    Eb, fb, _ = box
    if not hulls:
        return [(np.zeros((0, Eb.shape[1])), np.zeros(0), Eb, fb, ())]
    out = []
    choices = itertools.product(*[range(len(f)) for _, f in hulls])
    for choice in choices:
        # outside facet s of hull (E_s y >= f_s inside): -E_s y >= -f_s
        Eo = np.array([-hulls[o][0][s] for o, s in enumerate(choice)])
        fo = np.array([-hulls[o][1][s] for o, s in enumerate(choice)])
        out.append((Eo, fo, Eb, fb, tuple(choice)))
    return out


def region_adjacency(modes):
    J = len(modes)
    adj = [[False] * J for _ in range(J)]
    for a in range(J):
        for b in range(J):
            if a == b:
                adj[a][b] = True
            elif b > a:
                Pa = Polyhedron(modes[a].Ex, modes[a].fx)
                Pb = Polyhedron(modes[b].Ex, modes[b].fx)
                ok = not Pa.intersect(Pb).is_empty()
                adj[a][b] = adj[b][a] = ok
    return adj


