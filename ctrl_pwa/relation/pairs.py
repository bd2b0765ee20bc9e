"""Which pairs (i, j) of a concrete and an abstraction mode can be active
together: the cell bounding of design decision D4 and the pair pruning.

With the projected abstraction switching (D5) abstraction mode j is active
when pinv(P) x_1 lies in its region, so the pair (i, j) needs a point of
X_1^i whose projection lies in X_2^j (paper eq. (20),
`abstraction_cells`); with the abstraction switching on its own state the
pair's cell is the product of both regions.  `admissible_pairs` keeps the
pairs whose cell has an interior point (`PairReport`), and `pair_region`
gives a pair's region in z = [x_1; x_2] for the simulator.  The joint
matrices of a pair are built in `ctrl_pwa.relation.joint`; the matching with the
pairs in `ctrl_pwa.relation.matching_search.match_and_pair`.
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..geometry.adjacency import RegionRows, candidate_pairs
from ..config import get_default
from ..errors import DimensionError, ModelError, PairKeyError
from .modes import check_compatible, check_pairs, mode_data
from ..geometry.polyhedron import Polyhedron
from ..present.tables import pairs_table

__all__ = ["pair_region", "pair_regions", "abstraction_cells", "PairReport",
           "admissible_pairs"]

_SWITCHING = ("projected", "own")

# ---------------------------------------------------------------------------
# builders (paper eqs. (22), (20); D2, D4, D5)
# ---------------------------------------------------------------------------
def check_switching(switching):
    if switching not in _SWITCHING:
        raise ModelError(
            f"switching must be 'projected' (D5: abstraction mode j is the "
            f"one whose region contains pinv(P) x_1) or 'own' (it switches "
            f"on its own state x_2), got {switching!r}.")


def as_P(P, n, m):
    P = np.array(P, dtype=float)
    if P.ndim == 1 and m == 1:
        P = P.reshape(-1, 1)
    if P.shape != (n, m):
        raise DimensionError(
            f"P has shape {P.shape}, expected (n, m) = ({n}, {m}).")
    return P


def abstraction_cells(abstraction, P):
    """Regions of the abstraction written in the state space of x_1 (D5).

    Paper eq. (20) uses E_cj x_1 >= f_cj for the partition of
    x_2 seen from x_1.  Design decision D5 takes E_cj = E_aj pinv(P) and
    f_cj = f_aj: abstraction mode j is active when pinv(P) x_1 lies in
    X_2^j.  Since pinv(P) P = I for injective P, E_cj P = E_aj.

    Parameters
    ----------
    abstraction : control.StateSpace or PWASystem
        For a StateSpace the single region is all of R^n.
    P : array_like (n, m)

    Returns
    -------
    list of Polyhedron
        One region in R^n per abstraction mode.

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import abstraction_cells
    >>> cells = abstraction_cells(ct.ss(0, 1, 1, 0), [[1.0], [0.0]])
    >>> len(cells), cells[0].dim, cells[0].nconstraints
    (1, 2, 0)
    """
    abs_ = mode_data(abstraction, "abstraction")
    m = abs_.nstates
    P = np.array(P, dtype=float)
    if P.ndim == 1 and m == 1:
        P = P.reshape(-1, 1)
    if P.ndim != 2 or P.shape[1] != m:
        raise DimensionError(
            f"P has shape {P.shape}, expected (n, {m}).")
    Pp = np.linalg.pinv(P)
    return [Polyhedron(X.E @ Pp, X.f, dim=P.shape[0]) for X in abs_.regions]

def ebar_rows(con, abs_, P, pair, switching, Pp=None):
    """Rows of Ebar (D4) and the abstraction rows (E_c, f_c) in x_1-space
    (``Pp``: pinv(P) if the caller has it)."""
    i, j = pair
    n, m = con.nstates, abs_.nstates
    Xi, Xj = con.regions[i], abs_.regions[j]
    rows = [np.hstack([Xi.E, Xi.E @ P, -Xi.f[:, None]])]
    if switching == "projected":
        Ec = (Xj.E @ (np.linalg.pinv(P) if Pp is None else Pp)
              if Xj.nconstraints else np.zeros((0, n)))
        fc = Xj.f.copy()
        rows.append(np.hstack([Ec, Ec @ P, -fc[:, None]]))
    else:
        Ec, fc = np.zeros((0, n)), np.zeros(0)
        rows.append(np.hstack([np.zeros((Xj.nconstraints, n)), Xj.E,
                               -Xj.f[:, None]]))
    Ebar = np.vstack(rows) if rows else np.zeros((0, n + m + 1))
    return Ebar, Ec, fc

def pair_region(concrete, abstraction, P, pair, *, switching="projected"):
    """Region of the pair (i, j) in the closed-loop state z = [x_1; x_2].

    This is where the simulator keeps the pair active (the cell of paper
    eq. (20) written in (x_1, x_2) instead of omega):

    * ``"projected"`` (D5): ``{E_i x_1 >= f_i, E_cj x_1 >= f_cj}`` with
      ``E_cj = E_aj pinv(P)``, ``f_cj = f_aj`` (no x_2 columns);
    * ``"own"``: ``{E_i x_1 >= f_i, E_aj x_2 >= f_aj}``.

    Parameters
    ----------
    concrete : PWASystem or control.StateSpace
        The concrete system (regions X_1^i).
    abstraction : control.StateSpace or PWASystem
        The abstraction (regions X_2^j).
    P : array_like (n, m)
        The common map of the matching.
    pair : tuple (i, j)
        The pair (0-based).
    switching : {'projected', 'own'}
        How the abstraction switches (D5).

    Returns
    -------
    Polyhedron
        In R^(n+m).

    Examples
    --------
    >>> import control as ct
    >>> from ctrl_pwa import pair_region
    >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    >>> Z = pair_region(conc, ct.ss(0, 1, 1, 0), [[1], [0]], (0, 0))
    >>> Z.dim, Z.nconstraints
    (3, 0)
    """
    return pair_regions(concrete, abstraction, P, [pair],
                        switching=switching)[0]


def pair_regions(concrete, abstraction, P, pairs, *, switching="projected"):
    """`pair_region` of every pair of ``pairs``, in their order (an
    extension beyond the paper, for many pairs): the systems are
    normalised, P checked and pinv(P) formed once, not per pair, so
    10,000 pairs cost 10,000 stacks of rows; each region is the one
    `pair_region` gives, bit for bit.

    Parameters
    ----------
    concrete, abstraction, P, switching
        As for `pair_region`.
    pairs : sequence of tuple (i, j)
        The pairs (0-based; repeats are dropped, as `check_pairs` does).

    Returns
    -------
    list of Polyhedron
        In R^(n+m), one per (distinct) pair.

    Examples
    --------
    >>> import control as ct
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.relation.pairs import pair_regions
    >>> sys = cp.PWASystem([ct.ss(-1, 1, 1, 0)] * 2,
    ...                    [cp.Polyhedron([[-1.0]], [0.0]),
    ...                     cp.Polyhedron([[1.0]], [0.0])])
    >>> Zs = pair_regions(sys, ct.ss(0, 1, 1, 0), [[1.0]], [(0, 0), (1, 0)])
    >>> [Z.E.tolist() for Z in Zs]
    [[[-1.0, 0.0]], [[1.0, 0.0]]]
    """
    check_switching(switching)
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    pairs = check_pairs(pairs, con, abs_)
    n, m = con.nstates, abs_.nstates
    P = as_P(P, n, m)
    Pp = np.linalg.pinv(P) if switching == "projected" else None
    out = []
    for i, j in pairs:
        Xi, Xj = con.regions[i], abs_.regions[j]
        rows = [np.hstack([Xi.E, np.zeros((Xi.nconstraints, m))])]
        if switching == "projected":
            Ec = Xj.E @ Pp
            rows.append(np.hstack([Ec, np.zeros((Xj.nconstraints, m))]))
        else:
            rows.append(np.hstack([np.zeros((Xj.nconstraints, n)), Xj.E]))
        out.append(Polyhedron(np.vstack(rows), np.concatenate([Xi.f, Xj.f]),
                              dim=n + m))
    return out


@dataclass(frozen=True, eq=False)
class PairReport:
    """Which pairs (i, j) have a joint cell with non-empty interior (D4).

    Attributes
    ----------
    pairs : list of tuple
        Admissible pairs, 0-based, in (i, j) order.
    pruned : list of (tuple, str)
        Discarded pairs with the reason.
    cells : dict
        ``(i, j) -> Polyhedron`` in omega-space (every pair, admissible or
        not), the cell {Ebar omega_bar >= 0} of paper eq. (20).
    switching : str
        "projected" or "own".

    Examples
    --------
    >>> import control as ct
    >>> from ctrl_pwa import admissible_pairs
    >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    >>> rep = admissible_pairs(conc, ct.ss(0, 1, 1, 0), [[1], [0]])
    >>> rep.pairs, rep.pruned
    ([(0, 0)], [])
    """

    pairs: list
    pruned: list
    cells: dict
    switching: str = "projected"

    def __str__(self):
        lines = [f"PairReport ({self.switching} switching): "
                 f"{len(self.pairs)} admissible pair(s), "
                 f"{len(self.pruned)} pruned"]
        if self.pairs:
            lines.append("  admissible (0-based): " + ", ".join(
                f"({i}, {j})" for i, j in self.pairs))
        for (i, j), why in self.pruned:
            lines.append(f"  pruned ({i}, {j}) [paper ({i + 1}, {j + 1})]: "
                         f"{why}")
        return "\n".join(lines)

    def to_pandas(self):
        """One row per pair (i, j) considered: ``mode_i``, ``mode_j``,
        ``admissible``, ``reason`` (`ctrl_pwa.present.tables.to_pandas`): the
        pair pruning of D4 as a table.

        Returns
        -------
        pandas.DataFrame

        Examples
        --------
        >>> import control as ct
        >>> from ctrl_pwa import admissible_pairs
        >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
        >>> rep = admissible_pairs(conc, ct.ss(0, 1, 1, 0), [[1], [0]])
        >>> rep.to_pandas().values.tolist()
        [[0, 0, True, '']]
        """
        return pairs_table(self)


def _classify(X, tol):
    """None when X has interior, else the reason it has none (a product
    of orthogonal intervals is decided in closed form,
    `Polyhedron.interior_witness`, else by the Chebyshev LP)."""
    if X.interior_witness(tol=tol)[0] is not None:
        return None
    center, r = X.chebyshev_center()
    if center is None or (r < 0 and not X.contains(center)):
        return "cell is empty"
    tol = get_default("polyhedron.interior_rtol", tol)
    if r > tol * max(1.0, float(np.linalg.norm(center))):
        return None
    return ("cell is lower-dimensional (Chebyshev radius 0): regions only "
            "touch")


def admissible_pairs(concrete, abstraction, P, *, switching="projected",
                     tol=None):
    """Admissible pairs (i, j): joint cells with non-empty interior (D4).

    The joint cell of paper eq. (20) is
    ``Omega_ij = {omega : Ebar_ij omega_bar >= 0}``.  Only pairs whose cell
    has an interior (LP: Chebyshev radius > ``tol * max(1, ||centre||)``)
    get an LMI.  The cell is the image of a set in z = [x_1; x_2] under the
    linear bijection (x_1, x_2) -> (x_1 - P x_2, x_2), so it has an
    interior exactly when that set does:

    * ``"projected"``: the set is ``S x R^m`` with
      ``S = X_1^i ∩ {E_cj x_1 >= f_cj}`` (a cylinder in omega-space), so
      the interior is decided on S in R^n.  This is equivalent and better
      conditioned than an LP on the unbounded cylinder.
    * ``"own"``: the set is ``X_1^i x X_2^j``, which has an interior when
      both factors have one.

    Parameters
    ----------
    concrete : PWASystem (or control.StateSpace)
    abstraction : control.StateSpace or PWASystem
    P : array_like (n, m)
    switching : {"projected", "own"}
    tol : float, optional
        Interior tolerance; default ``defaults["polyhedron.interior_rtol"]``
        (`~ctrl_pwa.tolerances.INTERIOR_RTOL`), read at call time.

    Returns
    -------
    PairReport

    Examples
    --------
    Two strips x <= 0, x >= 0 of a 1-D concrete system against an
    abstraction on the same strips:

    >>> import control as ct, ctrl_pwa as cp
    >>> m = ct.ss(-1.0, 1.0, 1.0, 0)
    >>> halves = [([[-1.0]], [0.0]), ([[1.0]], [0.0])]
    >>> conc = cp.PWASystem([m, m], halves)
    >>> absys = cp.PWASystem([m, m], halves)
    >>> rep = cp.admissible_pairs(conc, absys, [[1.0]])
    >>> rep.pairs
    [(0, 0), (1, 1)]
    >>> pair, why = rep.pruned[0]
    >>> pair
    (0, 1)
    >>> print(why)
    cell is lower-dimensional (Chebyshev radius 0): regions only touch
    """
    check_switching(switching)
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    check_compatible(con, abs_)
    n, m = con.nstates, abs_.nstates
    P = as_P(P, n, m)
    N1, N2 = con.nmodes, abs_.nmodes
    reasons = {}                # (i, j) -> reason, for pairs decided by LP
    if switching == "projected":
        Pp = np.linalg.pinv(P)
        cj = [Polyhedron(X.E @ Pp, X.f, dim=n) for X in abs_.regions]
        # Only pairs whose outer intervals meet along every row direction
        # can have a cell with interior (ctrl_pwa.geometry.adjacency); the others
        # are separated by more than tol along a common direction, so
        # their cell is empty (what the LP would find).  The candidates
        # get the LP of `_classify`.
        cand = _candidate_cells(con.regions, cj, tol)
        for i, j in cand:
            X = con.regions[i] if cj[j].nconstraints == 0 else \
                con.regions[i].intersect(cj[j])
            reasons[(i, j)] = _classify(X, tol)
        default = "cell is empty"
    else:
        # "own": the cell has interior when both factors have one, so one
        # LP per region instead of one per pair
        ci = [_classify(X, tol) for X in con.regions]
        ca = [_classify(X, tol) for X in abs_.regions]
        for i in range(N1):
            for j in range(N2):
                why = None
                if ci[i] is not None:
                    why = f"concrete region {i}: {ci[i]}"
                elif ca[j] is not None:
                    why = f"abstraction region {j}: {ca[j]}"
                reasons[(i, j)] = why
        default = None
    pairs = sorted(p for p, why in reasons.items() if why is None)
    pruned = _PrunedPairs(N1, N2, reasons, default)
    cells = _PairCells(con, abs_, P, switching)
    return PairReport(pairs=pairs, pruned=pruned, cells=cells,
                      switching=switching)


def _candidate_cells(regions, cells, tol):
    """Pairs (i, j) of a concrete region and an abstraction cell (both in
    x_1-space) whose outer intervals meet along every row direction
    (`ctrl_pwa.geometry.adjacency.candidate_pairs`, a sort instead of a loop over
    all pairs)."""
    n1 = len(regions)
    if len(cells) == 1 and cells[0].nconstraints == 0:
        return [(i, 0) for i in range(n1)]
    rows = RegionRows(list(regions) + list(cells))
    I, J, _, _ = candidate_pairs(rows, tol)
    sel = (I < n1) & (J >= n1)
    return sorted(zip(I[sel].tolist(), (J[sel] - n1).tolist()))


class _PrunedPairs(Sequence):
    """The discarded pairs ``((i, j), reason)`` in (i, j) order, generated
    on demand: pairs decided by an LP keep their reason, every other pair
    not admissible has ``default`` (nothing of size nmodes^2 is stored).
    With ``default=None`` every pair was decided by an LP."""

    def __init__(self, n1, n2, reasons, default):
        self._n1, self._n2 = n1, n2
        self._reasons = {p: w for p, w in reasons.items() if w is not None}
        self._adm = {p for p, w in reasons.items() if w is None}
        self._default = default

    def __iter__(self):
        if self._default is None:
            yield from sorted(self._reasons.items())
            return
        for i in range(self._n1):
            for j in range(self._n2):
                why = self._reasons.get((i, j))
                if why is not None:
                    yield ((i, j), why)
                elif (i, j) not in self._adm:
                    yield ((i, j), self._default)

    def __len__(self):
        if self._default is None:
            return len(self._reasons)
        return self._n1 * self._n2 - len(self._adm)

    def __getitem__(self, k):
        return list(self)[k]

    def __eq__(self, other):
        try:
            return list(self) == list(other)
        except TypeError:
            return NotImplemented

    def __repr__(self):
        return repr(list(self))


class _PairCells(Mapping):
    """``(i, j) -> Polyhedron`` cell of every pair in omega-space, built on
    access (paper eq. (20))."""

    def __init__(self, con, abs_, P, switching):
        self._con, self._abs, self._P, self._sw = con, abs_, P, switching

    def __getitem__(self, pair):
        i, j = (int(k) for k in pair)
        if not (0 <= i < self._con.nmodes and 0 <= j < self._abs.nmodes):
            raise PairKeyError(
                f"pair ({i}, {j}) does not exist: the concrete system has "
                f"modes 0..{self._con.nmodes - 1} and the abstraction "
                f"0..{self._abs.nmodes - 1}.")
        Ebar, _, _ = ebar_rows(self._con, self._abs, self._P, (i, j),
                                self._sw)
        N = self._con.nstates + self._abs.nstates
        return Polyhedron(Ebar[:, :-1], -Ebar[:, -1], dim=N)

    def __iter__(self):
        for i in range(self._con.nmodes):
            for j in range(self._abs.nmodes):
                yield (i, j)

    def __len__(self):
        return self._con.nmodes * self._abs.nmodes
