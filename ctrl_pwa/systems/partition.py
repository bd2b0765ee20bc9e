"""The partition of a PWA system: are its regions X^i of paper eq. (1)
full-dimensional, non-overlapping, and do they cover a domain?

`PartitionReport` is the result of `PWASystem.check`; `find_empty`,
`find_overlaps` and `find_gaps` are the checks behind it and behind the
constructor's validation of the regions (the gaps by an exact recursive
polyhedral set difference).
"""

from dataclasses import dataclass, field

import numpy as np

from ..config import get_default
from ..geometry.adjacency import RegionAdjacency, RegionRows, candidate_pairs
from ..geometry.polyhedron import Polyhedron
from ..present.tables import partition_table

__all__ = ["PartitionReport"]


def find_empty(regions, tol=None):
    """Indices (and radii) of the regions without interior."""
    out = []
    for k, R in enumerate(regions):
        c, r = R.interior_witness(tol=tol)
        if c is None:
            out.append((k, r))
    return out


def find_overlaps(regions, tol=None):
    """Pairs (i, j, witness), i < j, whose intersection has interior.

    Only candidate pairs (outer intervals overlapping along every row
    direction, `ctrl_pwa.geometry.adjacency`) get an LP; the result is the one of
    an LP for every pair.
    """
    return RegionAdjacency(regions, tol=tol, facets=False).overlaps


def _separated(P, Q, tol=None):
    """True when P and Q cannot share interior because their outer
    intervals along a common row direction overlap by at most ``tol``
    (no LP; see `ctrl_pwa.geometry.adjacency`).  False means "maybe"."""
    tol = get_default("polyhedron.interior_rtol", tol)
    rows = RegionRows([P, Q])
    return len(candidate_pairs(rows, tol)[0]) == 0


def _tighten(P):
    """P with only the tightest of each group of parallel rows of the same
    orientation (the others are implied), or None when two opposite rows
    leave no interior (an empty interval, decided without an LP)."""
    rows = RegionRows([P])
    keep = []
    best = {}
    for r in range(P.nconstraints):
        d = int(rows.row_dir[r])
        if d < 0:
            keep.append(r)
            continue
        k = (d, rows.row_sign[r] > 0)
        if k not in best or rows.row_off[r] > rows.row_off[best[k]]:
            best[k] = r
    for (d, pos), r in best.items():
        if pos and (d, False) in best:
            width = -rows.row_off[best[(d, False)]] - rows.row_off[r]
            if width <= 0:
                return None
    keep = sorted(keep + list(best.values()))
    return Polyhedron(P.E[keep], P.f[keep], dim=P.dim)


def _difference(P, Q, tol=None):
    """Pieces (closed polyhedra with interior) covering P minus Q.

    With Q = {E x >= f} of rows k = 0..b-1, the k-th piece is
    P and {E_l x >= f_l, l < k} and {E_k x <= f_k}; the pieces cover the
    closure of P \\ Q and intersect only on boundaries.
    """
    if _separated(P, Q, tol) or \
            P.intersect(Q).interior_witness(tol=tol)[0] is None:
        return [P]                 # Q does not cut P: keep P whole
    pieces = []
    E, f = P.E, P.f
    for k in range(Q.nconstraints):
        rows_E = np.vstack([E, Q.E[:k], -Q.E[k:k + 1]])
        rows_f = np.concatenate([f, Q.f[:k], -Q.f[k:k + 1]])
        piece = _tighten(Polyhedron(rows_E, rows_f, dim=P.dim))
        if piece is not None and \
                piece.interior_witness(tol=tol)[0] is not None:
            pieces.append(piece)
    return pieces


def find_gaps(domain, regions, tol=None):
    """Witness points of the parts of ``domain`` covered by no region.

    Exact recursive polyhedral set difference ``domain - R_0 - R_1 - ...``,
    keeping only pieces with non-empty interior; one witness (Chebyshev
    centre) per remaining piece.
    """
    pieces = [domain] if domain.interior_witness(tol=tol)[0] is not None \
        else []
    for R in regions:
        new = []
        for piece in pieces:
            new.extend(_difference(piece, R, tol))
        pieces = new
        if not pieces:
            break
    return [p.interior_witness(tol=tol)[0] for p in pieces]


@dataclass
class PartitionReport:
    """Result of `PWASystem.check`: does the partition of paper eq. (1)
    consist of full-dimensional, non-overlapping regions covering a domain?

    Attributes
    ----------
    empty : list of int
        Regions without interior.
    overlaps : list of (int, int, ndarray)
        Region pairs ``(i, j)`` whose intersection has interior, with a
        witness point (Chebyshev centre of the intersection).
    gaps : list of ndarray
        Witness points of the domain covered by no region (one per piece of
        the uncovered set); empty when no domain was given.
    domain : Polyhedron or None
        The domain the gaps were computed in.

    Examples
    --------
    >>> import numpy as np, control as ct, ctrl_pwa as cp
    >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> sys = cp.PWASystem([m, m], [([[-1.0]], [1.0]), ([[1.0]], [2.0])])
    >>> rep = sys.check(domain=cp.Polyhedron([[1.0], [-1.0]], [-5.0, -5.0]))
    >>> rep.ok, len(rep.gaps), round(float(rep.gaps[0][0]), 6)
    (False, 1, 0.5)
    """

    empty: list = field(default_factory=list)
    overlaps: list = field(default_factory=list)
    gaps: list = field(default_factory=list)
    domain: object = None

    @property
    def ok(self):
        """True when there are no empty regions, overlaps or gaps."""
        return not (self.empty or self.overlaps or self.gaps)

    def __str__(self):
        if self.ok:
            tail = " covering the domain" if self.domain is not None else ""
            return f"PartitionReport: ok (no empty regions, no overlaps{tail})"
        lines = ["PartitionReport: problems found"]
        for k in self.empty:
            lines.append(f"  region {k} has no interior")
        for i, j, w in self.overlaps:
            lines.append(f"  regions {i} and {j} overlap, e.g. at "
                         f"{np.array2string(np.asarray(w), precision=4)}")
        for w in self.gaps:
            lines.append(f"  gap: no region contains "
                         f"{np.array2string(np.asarray(w), precision=4)}")
        return "\n".join(lines)

    def to_pandas(self):
        """One row per problem: ``problem`` ("empty", "overlap", "gap"),
        ``region``, ``other_region``, ``witness``
        (`ctrl_pwa.present.tables.to_pandas`): the partition check of the regions
        X_i of paper eq. (1) as a table.

        Examples
        --------
        >>> import control as ct, ctrl_pwa as cp
        >>> m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
        >>> sys = cp.PWASystem([m, m], [([[-1.0]], [1.0]), ([[1.0]], [2.0])])
        >>> sys.check().to_pandas().shape        # no domain: no gaps
        (0, 4)
        """
        return partition_table(self)
