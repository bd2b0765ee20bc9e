"""The joint system of a pair (i, j): the error state omega = [x~; x_2].

Paper eqs. (5), (11) and (22),
with the cell bounding of paper eqs. (8) and
(20).  The matrices are derived, not copied from the typeset
blocks (design decision D2): with the interface of paper eq. (21)::

    x~'  = (A_i + B_i K_i) x~ + (B_i R_ij - P G_j)(L_j x_2 + u~_2)
           + Delta_ij x_2 + c_i
    x_2' = (F_j + G_j L_j) x_2 + G_j u~_2

where Delta_ij = A_i P + B_i Q_ij - P F_j is the matching residual (zero
when the matching equations of paper eq. (9) hold exactly), and
e = y_1 - y_2 = C_i x~ + (C_i P - H_j) x_2 (the second term vanishes when
H_j = C_i P).

`joint_system` gives the joint matrices of a pair.  The cell bounding of
D4 (projected abstraction switching, D5, or the abstraction switching on
its own state), the pair's region in z = [x_1; x_2] for the simulator and
the admissible pairs live in `ctrl_pwa.relation.pairs`; the matching together with
the pairs (`match_and_pair`) in `ctrl_pwa.relation.matching_search`.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import PWATypeError
from ..frozen import FrozenDict, frozen_value
from .interface import Interface
from .modes import check_compatible, check_pairs, mode_data, pinv_each
from .pairs import as_P, check_switching, ebar_rows
from ..geometry.polyhedron import Polyhedron

__all__ = ["JointSystem", "joint_system", "joint_systems"]


class FrozenMeta(FrozenDict):
    """The read-only ``meta`` of a `JointSystem` (an extension beyond the
    paper, issue 19 item 3): a certificate proven for a joint system must
    not see the data its bounds read change afterwards."""

    __slots__ = ()

    refusal = ("a joint system's meta cannot be changed (a certificate "
               "proven for it reads the gains L and the offsets there): "
               "build a new joint system, e.g. dataclasses.replace(J, "
               "meta={**J.meta, key: value}).")


@dataclass(frozen=True, eq=False)
class JointSystem:
    """Joint system of the pair ``(i, j)`` (paper eq. (22)).

    With N = n + m and omega_bar = [omega; 1]:

        omega'  = A' omega + B'_1 x_2 + B'_2 u~_2 + C_c c
        e       = C' omega
        cell    : Ebar @ omega_bar >= 0          (D4)

    Attributes
    ----------
    pair : tuple of int
        ``(i, j)``, 0-based concrete and abstraction mode.
    n, m : int
        Concrete and abstraction state dimensions.
    A_prime : ndarray (N, N)
        blkdiag(A_i + B_i K_i, F_j + G_j L_j).
    B1 : ndarray (N, m)
        B'_1 = [(B_i R_ij - P G_j) L_j + Delta_ij; 0].
    B2 : ndarray (N, q)
        B'_2 = [B_i R_ij - P G_j; G_j].
    C_prime : ndarray (k, N)
        [C_i, C_i P - H_j], which is [C_i, 0] when the output matching
        equation H_j = C_i P holds (always, except for pairs matched with
        ``exact=False``).
    Ebar : ndarray (b, N + 1)
        Cell bounding acting on omega_bar (rows >= 0 inside the cell).
    Delta : ndarray (n, m)
        Matching residual A_i P + B_i Q_ij - P F_j.
    c_bound : float
        Bound on ||c_i(t)|| = ||offset_i + w(t)|| (Euclidean, D8); for a
        structured disturbance (``D`` given) the bound on the coordinates
        in range D: ||D' offset_i + c(t)||.
    meta : dict
        Extra information from the builder (see `joint_system`); stored
        as a read-only mapping (`FrozenMeta`) of read-only arrays.
    D : ndarray (n, q) or None
        Disturbance directions of mode i (extension beyond the paper,
        docs/theory/structured.md): the forcing is C_c c with
        C_c = [D; 0].  None: D = I, the paper's model.
    c_perp : float
        Bound on the remainder outside range D, which enters through
        [I_n; 0] (`C_perp`); 0 when there is none.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> J = asim.joint(0, 0)
    >>> J.N, J.Abar.shape, J.is_cone
    (8, (9, 9), True)
    >>> bool(abs(J.Delta).max() == 0)        # exact matching
    True
    """

    pair: tuple
    n: int
    m: int
    A_prime: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C_prime: np.ndarray
    Ebar: np.ndarray
    Delta: np.ndarray
    c_bound: float
    meta: dict = field(default_factory=dict)
    D: object = None
    c_perp: float = 0.0

    def __post_init__(self):
        # read-only copies: a certificate proven for this joint system must
        # not see its data change afterwards (issue 19, item 3); the memory
        # is an immutable bytes object, so setflags(write=True) fails too
        for name in ("A_prime", "B1", "B2", "C_prime", "Ebar", "Delta", "D"):
            val = getattr(self, name)
            if val is None:
                continue
            try:
                a = np.asarray(val)
            except (TypeError, ValueError):
                continue                       # reported where it is used
            if a.dtype.kind in "biuf":
                a = a.astype(float, copy=False)
            if a.dtype.kind not in "fc":       # complex: refused by certify
                continue
            if a.flags.writeable or not isinstance(a.base, bytes):
                a = np.frombuffer(np.ascontiguousarray(a).tobytes(),
                                  dtype=a.dtype).reshape(a.shape)
            object.__setattr__(self, name, a)
        # meta too (the interface gains L, the offsets and residuals that
        # the precision's u2_sup form and the reports read): a read-only
        # mapping of read-only arrays
        if isinstance(self.meta, dict) and not isinstance(self.meta,
                                                          FrozenMeta):
            object.__setattr__(self, "meta",
                               frozen_value(self.meta, mapping=FrozenMeta))

    @property
    def N(self):
        """Dimension of omega, n + m."""
        return self.n + self.m

    @property
    def is_cone(self):
        """True when the cell is a cone (the paper's I_0): no affine row
        and column is needed (D7)."""
        return bool(np.all(self.Ebar[:, -1] == 0))

    @property
    def C_c(self):
        """How c enters omega': [I_n; 0], shape (N, n), or [D; 0], shape
        (N, q), for a structured disturbance."""
        if self.D is None:
            return np.vstack([np.eye(self.n), np.zeros((self.m, self.n))])
        D = np.asarray(self.D, dtype=float)
        return np.vstack([D, np.zeros((self.m, D.shape[1]))])

    @property
    def C_perp(self):
        """How the remainder r enters omega': [I_n; 0], shape (N, n)."""
        return np.vstack([np.eye(self.n), np.zeros((self.m, self.n))])

    @property
    def disturbance_channels(self):
        """The disturbance terms of the forcing as ``[(C, bound), ...]``:
        ``(C_c, c_bound)``, and ``(C_perp, c_perp)`` when c_perp > 0.  The
        forcing's disturbance part v_c satisfies
        ||Mbar^½ v_c|| <= sum ||Mbar^½ C|| bound (triangle inequality)."""
        out = [(self.C_c, float(self.c_bound))]
        if float(self.c_perp) > 0:
            out.append((self.C_perp, float(self.c_perp)))
        return out

    @property
    def cell(self):
        """The cell Omega_ij as a `Polyhedron` in omega-space."""
        return Polyhedron(self.Ebar[:, :-1], -self.Ebar[:, -1], dim=self.N)

    def _bar(self, X, rows_extra=1):
        return np.vstack([X, np.zeros((1, X.shape[1]))])

    @property
    def Abar(self):
        """Abar = blkdiag(A', 0), shape (N+1, N+1)."""
        out = np.zeros((self.N + 1, self.N + 1))
        out[:self.N, :self.N] = self.A_prime
        return out

    @property
    def B1bar(self):
        """B1bar = [B'_1; 0], shape (N+1, m)."""
        return self._bar(self.B1)

    @property
    def B2bar(self):
        """B2bar = [B'_2; 0], shape (N+1, q)."""
        return self._bar(self.B2)

    @property
    def C_c_bar(self):
        """[C_c; 0], shape (N+1, n)."""
        return self._bar(self.C_c)

    @property
    def Cbar(self):
        """Cbar = [C', 0], shape (k, N+1)."""
        return np.hstack([self.C_prime, np.zeros((self.C_prime.shape[0], 1))])


def joint_system(concrete, abstraction, interface, pair, *,
                 switching="projected", compensate_offsets=False):
    """Joint system of the pair (i, j) under the interface (paper eqs.
    (11), (22); cell bounding of paper eq. (20)).

    Derived as in D2 (omega = [x~; x_2], x~ = x_1 - P x_2)::

        A'  = blkdiag(A_i + B_i K_i, F_j + G_j L_j)
        B'1 = [(B_i R_ij - P G_j) L_j + Delta_ij; 0]
        B'2 = [B_i R_ij - P G_j; G_j]
        C'  = [C_i, C_i P - H_j]                (= [C_i, 0], D2)
        Delta_ij = A_i P + B_i Q_ij - P F_j     (0 for an exact matching)

    and the cell bounding of D4 on omega_bar = [x~; x_2; 1]:

    * ``switching="projected"`` (default, D5):
      ``Ebar = [[E_i, E_i P, -f_i], [E_cj, E_cj P, -f_cj]]`` with
      ``E_cj = E_aj pinv(P)``, ``f_cj = f_aj``;
    * ``switching="own"`` (the abstraction switches on x_2):
      ``Ebar = [[E_i, E_i P, -f_i], [0, E_aj, -f_aj]]``.

    A linear abstraction (region R^m) adds no rows.

    Parameters
    ----------
    concrete : PWASystem (or control.StateSpace)
    abstraction : control.StateSpace or PWASystem
    interface : Interface
        From `~ctrl_pwa.design_interface`; must cover ``pair``.
    pair : tuple (i, j)
        0-based concrete and abstraction mode.
    switching : {"projected", "own"}
    compensate_offsets : bool
        True when the interface also applies u_c,i = -pinv(B_i) offset_i
        (`ApproximateSimulation`'s default; an extension beyond the paper,
        see the theory page).  The matrices are unchanged and the affine
        input becomes (I - B_i pinv(B_i)) offset_i + w, so
        ``c_bound = ||(I - B_i pinv(B_i)) offset_i|| +
        disturbance_bound_i``.  False (default here): the paper's
        ``c_bound = ||offset_i|| + disturbance_bound_i``.

    Returns
    -------
    JointSystem
        ``c_bound`` as above; for a structured disturbance
        (``concrete.disturbance_matrix`` D_i, not the identity),
        ``D = D_i``, ``c_bound = ||D_i' off|| + disturbance_bound_i`` and
        ``c_perp = ||(I - D_i D_i') off|| + disturbance_remainder_i``, with
        ``off`` the residual offset (docs/theory/structured.md);
        ``meta`` holds ``switching``, ``u_offset`` (u_c,i, zeros when not
        compensated), ``residual_offset`` (the constant part of c that
        remains), ``E_c``, ``f_c`` (abstraction rows in
        x_1-space, empty for "own"), ``matching_residual`` (relative
        ||Delta_ij||) and ``x1_region`` (the pair's set in x_1-space for
        "projected").

    Examples
    --------
    >>> import numpy as np, control as ct
    >>> from ctrl_pwa import solve_matching, design_interface, joint_system
    >>> conc = ct.ss([[0, 1], [0, 0]], [[0], [1]], [[1, 0]], 0)
    >>> absys = ct.ss(0, 1, 1, 0)
    >>> sol = solve_matching(conc, absys)
    >>> itf = design_interface(conc, absys, sol, K=[[-1, -2]], L=[[-1]])
    >>> J = joint_system(conc, absys, itf, (0, 0))
    >>> J.A_prime.tolist()
    [[0.0, 1.0, 0.0], [-1.0, -2.0, 0.0], [0.0, 0.0, -1.0]]
    >>> J.B2.ravel().tolist(), J.Ebar.shape, J.is_cone
    ([-1.0, 0.0, 1.0], (0, 4), True)
    """
    return joint_systems(concrete, abstraction, interface, [pair],
                         switching=switching,
                         compensate_offsets=compensate_offsets)[0]


def joint_systems(concrete, abstraction, interface, pairs, *,
                  switching="projected", compensate_offsets=False):
    """`joint_system` of many pairs (paper eq. (22)),
    sharing what pairs have in common.

    The same joint systems, bit for bit, as `joint_system` pair by pair;
    pinv(P), pinv(B_i), ||A_i||_2 and ||F_j||_2 (the scale of the matching
    residual) are computed once instead of once per pair, the spectral
    norms by one batched SVD (which gives the values of
    `numpy.linalg.norm` matrix by matrix).

    Parameters
    ----------
    concrete : PWASystem (or control.StateSpace)
    abstraction : control.StateSpace or PWASystem
    interface : Interface
        From `~ctrl_pwa.design_interface`; must cover every pair.
    pairs : sequence of tuple (i, j)
        0-based concrete and abstraction modes (a repeated pair is built
        once).
    switching : {"projected", "own"}
    compensate_offsets : bool
        As for `joint_system`.

    Returns
    -------
    list of JointSystem
        One per distinct pair, in the order given.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa import joint_systems
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> Js = joint_systems(case.concrete, case.abstraction, asim.interface,
    ...                    asim.pairs)
    >>> [J.pair for J in Js] == asim.pairs
    True
    >>> bool((Js[1].A_prime == asim.joint(1, 0).A_prime).all())
    True
    """
    check_switching(switching)
    con = mode_data(concrete, "concrete")
    abs_ = mode_data(abstraction, "abstraction")
    check_compatible(con, abs_)
    if not isinstance(interface, Interface):
        raise PWATypeError("interface must be an Interface from "
                           "design_interface(), got "
                           f"{type(interface).__name__}.")
    pairs = check_pairs(pairs, con, abs_)
    n, m = con.nstates, abs_.nstates
    P = as_P(interface.P, n, m)
    Pp = np.linalg.pinv(P) if switching == "projected" and any(
        abs_.regions[j].nconstraints for _, j in pairs) else None
    nP = np.linalg.norm(P)
    used_i = sorted({i for i, _ in pairs})
    used_j = sorted({j for _, j in pairs})
    nA = dict(zip(used_i, _norms2([con.As[i] for i in used_i])))
    nF = dict(zip(used_j, _norms2([abs_.As[j] for j in used_j])))
    Bp = (dict(zip(used_i, pinv_each([con.Bs[i] for i in used_i])))
          if compensate_offsets else {})
    return [_joint(con, abs_, interface, pr, switching, P, Pp,
                   Bp.get(pr[0]), max(1.0, nA[pr[0]] * nP, nP * nF[pr[1]]))
            for pr in pairs]


def _norms2(mats):
    """||X||_2 of each matrix (0 for an empty one), by one batched SVD."""
    if not mats or mats[0].size == 0:
        return [0.0] * len(mats)
    return list(np.linalg.norm(np.stack(mats), 2, axis=(1, 2)))


def _joint(con, abs_, interface, pair, switching, P, Pp, Bp, scale):
    """The joint system of one pair, given the shared P, pinv(P),
    pinv(B_i) (None: offsets not compensated) and residual scale."""
    i, j = pair
    n, m = con.nstates, abs_.nstates
    K, L, R, Q = interface.gains((i, j))
    A, B, C = con.As[i], con.Bs[i], con.Cs[i]
    F, G = abs_.As[j], abs_.Bs[j]
    q = G.shape[1]

    Delta = A @ P + B @ Q - P @ F
    D = B @ R - P @ G
    A_prime = np.zeros((n + m, n + m))
    A_prime[:n, :n] = A + B @ K
    A_prime[n:, n:] = F + G @ L
    B1 = np.vstack([D @ L + Delta, np.zeros((m, m))])
    B2 = np.vstack([D, G]).reshape(n + m, q)
    # e = C_i x1 - H_j x2 = C_i x~ + (C_i P - H_j) x2
    C_prime = np.hstack([C, C @ P - abs_.Cs[j]])
    Ebar, Ec, fc = ebar_rows(con, abs_, P, (i, j), switching, Pp=Pp)
    off = np.asarray(con.offsets[i], dtype=float)
    u_offset = np.zeros(B.shape[1])
    if Bp is not None:
        u_offset = -Bp @ off
        off = off + B @ u_offset          # (I - B_i pinv(B_i)) offset_i
    Dm = None if con.dmatrix is None else np.asarray(con.dmatrix[i], float)
    if Dm is not None and Dm.shape == (n, n) and np.array_equal(Dm,
                                                                np.eye(n)):
        Dm = None          # D = I is the unstructured model: same path
    c_perp = 0.0
    if Dm is None:
        c_bound = float(np.linalg.norm(off) + con.dbound[i])
        if con.cperp is not None and con.cperp[i] > 0:
            c_bound = float(c_bound + con.cperp[i])
    else:
        # off = D (D' off) + (I - D D') off: the first part joins c, the
        # second the remainder channel
        off_D = Dm.T @ off
        c_bound = float(np.linalg.norm(off_D) + con.dbound[i])
        c_perp = float(np.linalg.norm(off - Dm @ off_D) + con.cperp[i])
    meta = {
        "switching": switching,
        "u_offset": u_offset,
        "residual_offset": off,
        "E_c": Ec,
        "f_c": fc,
        "matching_residual": float(np.linalg.norm(Delta) / scale),
        # u_2 = L_j x_2 + u~_2: B'_1 x_2 + B'_2 u~_2 = [D u_2 + Delta x_2;
        # G u~_2] (the u2_sup form of the precision)
        "L": np.asarray(L, dtype=float).copy(),
        "output_residual": C @ P - abs_.Cs[j],
        "x1_region": (con.regions[i].intersect(Polyhedron(Ec, fc, dim=n))
                      if switching == "projected" and Ec.shape[0]
                      else con.regions[i]),
    }
    return JointSystem(pair=(i, j), n=n, m=m, A_prime=A_prime, B1=B1, B2=B2,
                       C_prime=C_prime, Ebar=Ebar, Delta=Delta,
                       c_bound=c_bound, meta=meta, D=Dm, c_perp=c_perp)
