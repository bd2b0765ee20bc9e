"""The per-mode data of a system, the one reader of its matrices.

`mode_data` turns a `control.StateSpace` (one mode whose region is all of
R^n, paper Theorem 1) or a `~ctrl_pwa.PWASystem` (paper eq. (1), Theorem 2)
into per-mode lists (`ModeData`); `check_compatible` and `check_pairs`
check a concrete system and an abstraction, and a list of pairs (i, j),
against each other.  The matching equations (`ctrl_pwa.relation.matching`),
the pairs, the joint systems and the gain design read systems only
through these.
"""

from dataclasses import dataclass

import numpy as np
import control as ct

from ..errors import DimensionError, MatchingError, ModelError, PWATypeError
from ..geometry.polyhedron import Polyhedron

__all__ = []

# ---------------------------------------------------------------------------
# normalisation of a linear system or a PWA system into per-mode lists
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ModeData:
    """Per-mode data of a StateSpace (one mode, universe) or a PWASystem."""

    As: list
    Bs: list
    Cs: list
    regions: list
    offsets: list
    dbound: np.ndarray
    linear: bool
    #: per-mode disturbance directions D_i (n, q_i), or None (D_i = I)
    dmatrix: list = None
    #: per-mode bound on the disturbance outside range D_i (zeros if None)
    cperp: np.ndarray = None

    @property
    def nmodes(self):
        return len(self.As)

    @property
    def nstates(self):
        return self.As[0].shape[0]

    @property
    def ninputs(self):
        return self.Bs[0].shape[1]

    @property
    def noutputs(self):
        return self.Cs[0].shape[0]


def pinv_each(mats):
    """``[numpy.linalg.pinv(X) for X in mats]`` by one batched call.

    The batched SVD gives the values of the matrix-by-matrix calls, bit
    for bit (numpy loops the same LAPACK call), at a tenth of the cost
    for a thousand small matrices.  Matrices of different shapes, or
    empty ones, are taken one by one.  Not re-exported at the top level.

    Parameters
    ----------
    mats : sequence of ndarray (r, c)

    Returns
    -------
    list of ndarray (c, r)

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.relation.modes import pinv_each
    >>> pinv_each([np.array([[2.0], [0.0]]), np.array([[0.0], [4.0]])])[1]
    array([[0.  , 0.25]])
    """
    mats = [np.asarray(X, dtype=float) for X in mats]
    if not mats:
        return []
    if mats[0].size == 0 or any(X.shape != mats[0].shape for X in mats):
        return [np.linalg.pinv(X) for X in mats]
    return list(np.linalg.pinv(np.stack(mats)))


def _ss_mats(sys, what):
    A, B, C = (np.array(M, dtype=float) for M in (sys.A, sys.B, sys.C))
    for name, M in (("A", A), ("B", B), ("C", C)):
        if not np.all(np.isfinite(M)):
            raise ModelError(f"{what}: {name} contains NaN or inf.")
    return A, B, C


def mode_data(sys, what="system"):
    """Normalise ``sys`` into lists As, Bs, Cs, regions, offsets.

    A `control.StateSpace` becomes one mode whose region is
    ``Polyhedron.universe(n)``; a PWA system (duck-typed: ``modes`` and
    ``regions`` attributes) gives one entry per mode.  The one reader of
    a system's per-mode matrices (A_i, B_i, C_i of paper eq. (1), or
    F_j, G_j, H_j of the abstraction) for the other modules of ctrl_pwa;
    not re-exported at the top level.

    Parameters
    ----------
    sys : control.StateSpace, PWASystem or ModeData
        The system (a `ModeData` is returned as it is).
    what : str
        Name of the system in error messages ("concrete", "abstraction").

    Returns
    -------
    ModeData

    Examples
    --------
    >>> import control as ct
    >>> from ctrl_pwa.relation.modes import mode_data
    >>> d = mode_data(ct.ss([[-1.0]], [[1.0]], [[1.0]], 0))
    >>> d.nmodes, d.As[0].tolist()
    (1, [[-1.0]])
    """
    if isinstance(sys, ModeData):
        return sys
    if isinstance(sys, ct.StateSpace):
        if not sys.isctime():
            raise ModelError(f"{what} must be continuous time (dt=0).")
        A, B, C = _ss_mats(sys, what)
        n = A.shape[0]
        return ModeData([A], [B], [C], [Polyhedron.universe(n)],
                      [np.zeros(n)], np.zeros(1), True)
    if hasattr(sys, "modes") and hasattr(sys, "regions"):
        As, Bs, Cs = [], [], []
        for k, mode in enumerate(sys.modes):
            A, B, C = _ss_mats(mode, f"{what} mode {k}")
            As.append(A)
            Bs.append(B)
            Cs.append(C)
        n = As[0].shape[0]
        regions = [r if isinstance(r, Polyhedron) else Polyhedron(*r)
                   for r in sys.regions]
        offsets = getattr(sys, "offsets", None)
        if offsets is None:
            offsets = [np.zeros(n) for _ in As]
        offsets = [np.asarray(c, dtype=float).reshape(-1) for c in offsets]
        db = getattr(sys, "disturbance_bound", None)
        db = np.zeros(len(As)) if db is None else np.broadcast_to(
            np.asarray(db, dtype=float), (len(As),)).copy()
        dm = getattr(sys, "disturbance_matrix", None)
        dm = None if dm is None else [np.asarray(Dk, dtype=float)
                                      for Dk in dm]
        cp_ = getattr(sys, "disturbance_remainder", None)
        cp_ = np.zeros(len(As)) if cp_ is None else np.broadcast_to(
            np.asarray(cp_, dtype=float), (len(As),)).copy()
        return ModeData(As, Bs, Cs, regions, offsets, db, False, dm, cp_)
    raise PWATypeError(
        f"{what} must be a control.StateSpace or a PWASystem, got "
        f"{type(sys).__name__}.")


def check_compatible(con, abs_):
    k1, k2 = con.noutputs, abs_.noutputs
    if k1 != k2:
        raise DimensionError(
            f"the concrete system has {k1} outputs but the abstraction has "
            f"{k2}; H_j = C_i P needs equal output sizes.")
    if abs_.nstates > con.nstates:
        raise DimensionError(
            f"the abstraction has {abs_.nstates} states, more than the "
            f"concrete system ({con.nstates}); an injective P in "
            f"R^({con.nstates}x{abs_.nstates}) cannot exist.")



def check_pairs(pairs, con, abs_):
    out, seen = [], set()
    for pr in pairs:
        i, j = (int(v) for v in pr)
        if not (0 <= i < con.nmodes and 0 <= j < abs_.nmodes):
            raise DimensionError(
                f"pair {tuple(pr)} is out of range: concrete modes are "
                f"0..{con.nmodes - 1}, abstraction modes 0..{abs_.nmodes - 1}"
                " (0-based).")
        if (i, j) not in seen:          # a set: O(1) with 10,000 pairs
            seen.add((i, j))
            out.append((i, j))
    if not out:
        raise MatchingError("no pairs given; pass at least one (i, j).")
    return out
