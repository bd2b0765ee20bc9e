"""The numpy data of one pair's LMIs in constraint generation
(`PairData`: its matrices, rows, weights and the hash that states pairs
with identical data once) and the form of the LMIs (`lmi_form`); see
`ctrl_pwa.certification.constraint_generation.loop` for the method."""

import hashlib
import weakref

import numpy as np

from ...config import get_default
from ...geometry.polyhedron import Polyhedron
from ...geometry.redundancy import redundant_rows
from ..certificate_lmis import balanced_matrices, lmi_matrices, norm2
from ..lmi import balanced_channel, margin_scale

__all__ = []


# ---------------------------------------------------------------------------
# per-pair data
# ---------------------------------------------------------------------------
class PairData:
    """Numpy data of one pair's LMIs in the chosen form.

    (L1), (L2) live in dimension ``D`` (N + 1 when lifted, else N) with
    rows ``E2``; (L3) lives in dimension ``D3`` with ``A3``, ``Lam3``,
    ``E3``, ``blk3``.  ``D3 == D`` except for a degenerate cell in the
    lifted form, whose (L3) is stated in omega only (``D3 = N``): its
    multipliers live on the homogeneous rows, so the lifted (L3) is the
    reduced one bordered by a zero row and column, and stating the reduced
    one keeps the problem strictly feasible.

    With a ``balance`` T (`ctrl_pwa.certification.lmi.balance_scales`, one
    for all pairs) every matrix is the balanced problem's, omega = T
    omega_s, as the monolithic problem states it: A'_s = T^-1 A' T,
    C'_s = C' T, Ebar_s = Ebar blkdiag(T, 1) (`balanced_matrices`), the
    gain channels T^-1 B (`balanced_channel`), among them the shared
    disturbance channel T^-1 [I_n; 0] = [diag(``cdiag``); 0], and the
    margin scale of the balanced data (`margin_scale`).  The multipliers
    are those of the original problem (E_s omega_s = E omega), and the
    master's M_s is the original M = T^-1 M_s T^-1.  ``unit`` is the
    floor of the relative scales that `Certificate.verify` uses through
    the congruence, min(Tb)^2.

    ``cell_rows`` (`cell_rows`: the rows of the cell that the others do
    not imply) restricts the S-procedure of a non-degenerate lifted cell
    to those rows, unless that would leave its affine rows of one sign
    (then every row stays, and the form of the pair does not change).
    The multipliers of the other rows are zero (`rows` says which rows
    carry them), so the certificate holds on the cell whatever rows are
    left out; leaving out implied rows only makes the problem smaller.
    """

    __slots__ = ("pair", "J", "D", "D3", "CtC", "E2", "A3", "Lam3", "E3",
                 "blk3", "rows", "mg", "terms", "b", "key", "decay",
                 "weight", "degenerate", "cbound", "n", "ckey", "cdiag",
                 "cweight", "unit")

    def __init__(self, J, lam, form, margin, ubar_sup, x2_sup, balance=None,
                 cell_rows=None):
        N = J.N
        self.pair = tuple(int(k) for k in J.pair)
        self.J = J
        T = None if balance is None else np.asarray(balance, dtype=float)
        # the lifted matrices Abar, Cbar, Ebar (balanced: the congruence by
        # blkdiag(T, 1)); their omega blocks are A', C' and Ebar[:, :N]
        mats = lmi_matrices(J, lam, True)
        if T is not None:
            mats = balanced_matrices(mats, T)
        Ebar = mats.E
        self.b = Ebar.shape[0]
        g = Ebar[:, -1]
        Ap = mats.A[:N, :N]
        Cp = mats.C[:, :N]
        self.degenerate = bool(np.any(g != 0)
                               and not (np.any(g > 0) and np.any(g < 0)))
        homog = np.flatnonzero(g == 0)
        if form == "lifted":
            self.D = N + 1
            C = np.hstack([Cp, np.zeros((Cp.shape[0], 1))])
            if self.degenerate:
                self.rows = homog
                self.E2 = Ebar[homog]
                self.D3 = N
                self.A3, self.E3 = Ap, Ebar[homog, :N]
                self.Lam3, self.blk3 = lam * np.eye(N), np.eye(N)
            else:
                self.rows = np.arange(self.b)
                if cell_rows is not None and len(cell_rows) < self.b:
                    gk = g[cell_rows]
                    if np.any(gk > 0) and np.any(gk < 0):
                        self.rows = np.asarray(cell_rows, dtype=np.intp)
                        Ebar = Ebar[self.rows]
                self.E2 = Ebar
                self.D3 = N + 1
                A = np.zeros((N + 1, N + 1))
                A[:N, :N] = Ap
                self.A3, self.E3 = A, Ebar
                self.Lam3 = np.diag([lam] * N + [0.0])
                self.blk3 = np.diag([1.0] * N + [0.0])
        else:
            # cone form: all rows are homogeneous; reduced form (m = 0):
            # multipliers only on the homogeneous rows (f_k = 0)
            self.D = self.D3 = N
            C = Cp
            self.rows = homog
            self.E2 = self.E3 = Ebar[homog, :N]
            self.A3, self.Lam3, self.blk3 = Ap, lam * np.eye(N), np.eye(N)
        self.CtC = C.T @ C
        self.mg = margin * margin_scale(J, T)
        if T is None:
            self.unit = 1.0
        else:                    # Certificate.verify's floor, min(Tb)^2
            self.unit = float(min(T.min(), 1.0) if form == "lifted"
                              else T.min()) ** 2
        # the three D9 gain terms (B, w); C_c = [I_n; 0] is the same for
        # every pair, so its term c_bound^2 lambda_max(M_11) (balanced:
        # of diag(cdiag) M_11 diag(cdiag)) shares one epigraph variable in
        # the master (``cbound``, not in ``terms``)
        # A structured disturbance (C_c = [D_i; 0], maybe a remainder
        # channel) is not the shared [I_n; 0]: its channels become
        # ordinary terms and the shared variable is not used for the pair.
        structured = getattr(J, "D", None) is not None or \
            float(getattr(J, "c_perp", 0.0)) > 0
        dist = J.disturbance_channels if structured else []
        self.terms = []
        for B, w in ((np.asarray(J.B2, float), ubar_sup), *dist,
                     (np.asarray(J.B1, float), x2_sup)):
            w = float(w)
            if w > 0 and B.size and float(np.max(np.abs(B))) > 0:
                self.terms.append((balanced_channel(B, T), w))
        self.cbound = 0.0 if structured else float(J.c_bound)
        self.n = J.n
        # the shared channel [I_n; 0] in the balanced coordinates
        self.cdiag = np.ones(self.n) if T is None else 1.0 / T[:self.n]
        self.cweight = self.cbound ** 2 * float(self.cdiag.max()) ** 2
        # (the decay rate does not depend on the coordinates)
        self.decay = -float(np.max(np.linalg.eigvals(
            np.asarray(J.A_prime, dtype=float)).real))
        self.weight = sum(w ** 2 * norm2(B) ** 2 for B, w in self.terms) \
            + self.cweight
        h = hashlib.sha1()
        for X in (self.A3, self.CtC, self.E2, self.E3,
                  np.array([self.mg, lam])):
            h.update(np.ascontiguousarray(X).tobytes())
            h.update(str(X.shape).encode())
        for B, w in self.terms:
            h.update(np.ascontiguousarray(B).tobytes())
            h.update(str((B.shape, w)).encode())
        h.update(str(self.cbound).encode())
        h.update(np.ascontiguousarray(self.cdiag).tobytes())
        self.key = h.hexdigest()
        # (L1) depends on C' only: pairs with equal C'C share it
        hc = hashlib.sha1(np.ascontiguousarray(self.CtC).tobytes())
        hc.update(str((self.CtC.shape, self.mg)).encode())
        self.ckey = hc.hexdigest()

    def mb3(self, Mb, M):
        """The Mbar of (L3): Mbar itself, or M on a degenerate lifted
        cell."""
        return Mb if self.D3 == self.D else M


#: `cell_rows` per joint system (immutable) and tolerance
_CELL_ROWS = weakref.WeakKeyDictionary()


def cell_rows(joints):
    """{pair: the indices of the rows of the pair's cell {Ebar omega_bar
    >= 0} that the other rows do not imply} (`ctrl_pwa.geometry.redundancy`,
    an extension beyond the paper; docs/scale.md), for the cells with
    affine rows (a cone's rows are never implied with a margin: the
    S-procedure keeps them all).  One batch of LPs for the joint systems
    not seen before; cached per joint system, so the lambda search
    computes them once.  A hyperplane arrangement repeats every hyperplane
    in every cell: 12 rows per cell, 5.9 of them needed on average on
    the sampled arrangement cells of stop 29 (200 cells in R^12,
    tests/family_modes.py)."""
    rtol = get_default("polyhedron.redundancy_rtol")
    out, need = {}, []
    for p, J in joints.items():
        hit = _CELL_ROWS.get(J, {}).get(rtol)
        if hit is not None:
            out[p] = hit
        elif np.any(np.asarray(J.Ebar)[:, -1] != 0):
            need.append(p)
    if need:
        Es = [np.asarray(joints[p].Ebar, dtype=float) for p in need]
        masks = redundant_rows([Polyhedron(E[:, :-1], -E[:, -1],
                                           dim=E.shape[1] - 1) for E in Es])
        for p, mask in zip(need, masks):
            keep = np.flatnonzero(~mask)
            keep.setflags(write=False)
            _CELL_ROWS.setdefault(joints[p], {})[rtol] = keep
            out[p] = keep
    return out


def shared_channel(pds):
    """The diagonal d of the shared disturbance channel [diag(d); 0]
    (T^-1 [I_n; 0], `PairData.cdiag`) of the pairs ``pds`` that use it
    (c_bound > 0), or None when none does: their term is
    c_bound^2 lambda_max(diag(d) M_11 diag(d))."""
    for pd in pds:
        if pd.cbound > 0:
            return pd.cdiag
    return None


def lmi_form(joints):
    """"cone" (every cell a cone), "lifted" (some affine cell has affine
    rows with right-hand sides of both signs, so the S-procedure can use
    them) or "reduced" (every affine cell is degenerate: the lifted form
    would only add m > 0 to the bound, so m = 0)."""
    affine = [np.asarray(J.Ebar, dtype=float)[:, -1] for J in joints.values()
              if np.any(np.asarray(J.Ebar)[:, -1] != 0)]
    if not affine:
        return "cone"
    if any(np.any(g > 0) and np.any(g < 0) for g in affine):
        return "lifted"
    return "reduced"


def mbar(M, m, lifted):
    if not lifted:
        return M
    N = M.shape[0]
    out = np.zeros((N + 1, N + 1))
    out[:N, :N] = M
    out[N, N] = m
    return out
