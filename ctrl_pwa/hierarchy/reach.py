"""Reachable tubes of the output error: exact along the nominal pairs,
sound across switching (an extension beyond the paper).

For a fixed sequence of pairs the closed loop is linear time-varying and
the error is affine in the disturbance, so its reachable set has the
support function of Proposition F1 (docs page "Tightness of the bounds")::

    h(zeta, t) = zeta' e_0(t) + cbar int_0^t ||Phi_11(t, s)' C' zeta|| ds .

`reach_bound` evaluates it on a time grid for a covering set of output
directions, with a rigorous quadrature error and a between-sample margin,
and checks with the tube itself which pairs any admissible run can be in.
While only pairs with the nominal dynamics are reachable the tube is exact
(a first-exit argument); where other pairs become reachable (a "window")
it is replaced by sound covers: a support-function enclosure of the
differential inclusion with the mode mismatch as a bounded input
(``"mismatch"``), and the comparison bound of D9 restarted from the tube
(``"trajectory"``).  Proofs: docs page "Reachable tubes" (theory/reach).

All pair sequences, matrix exponentials and supports are vectorised over
the directions; within a stretch of constant dynamics on a uniform grid the
supports of every node come from one backward sweep (a Toeplitz sum).
"""

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from ..certification import bounds as _bounds
from ..certification.pair_decay import PairTrajectoryBound
from ..errors import ReachError
from ..relation.pairs import pair_region

__all__ = ["ReachBound", "ReachWindow", "reach_bound", "covering_directions",
           "COVERS", "ReachMargins", "reach_margins", "reach_guarantee"]

#: Window covers of `reach_bound`, in the order they are tried.
COVERS = ("mismatch", "trajectory")

#: Relative tolerance under which two pairs' matrices count as equal (the
#: pairs of the paper cases agree to the last bit; documented on the page).
_SAME_RTOL = 1e-12
#: The mismatch cover is abandoned once it exceeds the trajectory cover by
#: this factor (it then only costs: measured, it diverges or stays above).
_GIVE_UP = 1.0
#: Strictness of the separation tests (relative to the row's scale).
_STRICT = 1e-9


# ---------------------------------------------------------------------------
# directions
# ---------------------------------------------------------------------------
def covering_directions(k, n_dirs=64):
    """Unit directions of R^k and a factor ``c`` such that every compact
    set K satisfies ``max_{x in K} ||x|| <= max_l h_K(zeta_l) / c`` (an
    extension beyond the paper; docs page "Reachable tubes", Lemma R2).

    k = 1: ``{+1, -1}``, c = 1.  k = 2: ``n_dirs`` equally spaced angles,
    c = cos(pi / n_dirs).  k >= 3: the points of a g-grid on the faces of
    the cube [-1, 1]^k, normalised, with c = sqrt(1 - (k - 1) / g^2) and g
    the largest grid with at most ``n_dirs`` points (at least
    ``floor(sqrt(k - 1)) + 1``).

    Parameters
    ----------
    k : int
        Dimension (the number of outputs).
    n_dirs : int
        Number of directions wanted (k = 2) or an upper limit (k >= 3).

    Returns
    -------
    Z : ndarray (D, k)
        Unit rows.
    c : float
        The covering factor, 0 < c <= 1.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.reach import covering_directions
    >>> Z, c = covering_directions(2, 64)
    >>> Z.shape, round(c, 6)
    ((64, 2), 0.998795)
    >>> Z3, c3 = covering_directions(3, 200)
    >>> bool(np.allclose(np.linalg.norm(Z3, axis=1), 1)), 0 < c3 < 1
    (True, True)
    """
    k = int(k)
    n_dirs = int(n_dirs)
    if k < 1:
        raise ReachError(f"covering_directions: k must be >= 1, got {k}.")
    if k == 1:
        return np.array([[1.0], [-1.0]]), 1.0
    if k == 2:
        if n_dirs < 3:
            raise ReachError(f"n_dirs must be >= 3 for 2 outputs, got "
                             f"{n_dirs}.")
        a = 2.0 * np.pi * np.arange(n_dirs) / n_dirs
        return np.column_stack([np.cos(a), np.sin(a)]), math.cos(
            math.pi / n_dirs)
    gmin = int(math.floor(math.sqrt(k - 1))) + 1
    g = gmin
    while 2 * k * (g + 2) ** (k - 1) <= n_dirs:
        g += 1
    ticks = np.linspace(-1.0, 1.0, g + 1)
    rows = []
    grids = np.meshgrid(*([ticks] * (k - 1)), indexing="ij")
    free = np.column_stack([G.reshape(-1) for G in grids])
    for i in range(k):
        for s in (1.0, -1.0):
            pts = np.insert(free, i, s, axis=1)
            rows.append(pts)
    Z = np.unique(np.vstack(rows), axis=0)
    Z = Z / np.linalg.norm(Z, axis=1, keepdims=True)
    return Z, math.sqrt(1.0 - (k - 1) / g ** 2)


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
class ReachWindow(tuple):
    """A window ``(t0, t1, pairs)`` of `ReachBound`: where the tube reaches
    pairs with other dynamics than the nominal pair's (an extension beyond
    the paper; docs page "Reachable tubes").

    Attributes
    ----------
    t0, t1 : float
    pairs : tuple of tuple
        Every pair some admissible run may be in during the window.
    cover : str or None
        The cover that gives the bound at the window's largest value
        ("mismatch", "trajectory"), or None when no sound cover applied.
    max_bound : dict
        Largest value of each cover in the window (``nan`` if it did not
        apply).
    reason : str
        Why a cover stopped applying, if one did.

    Examples
    --------
    >>> from ctrl_pwa.hierarchy.reach import ReachWindow
    >>> w = ReachWindow(1.0, 2.0, [(0, 0), (1, 0)], cover="trajectory")
    >>> t0, t1, pairs = w
    >>> t0, pairs, w.cover
    (1.0, ((0, 0), (1, 0)), 'trajectory')
    """

    def __new__(cls, t0, t1, pairs, cover=None, max_bound=None, reason=""):
        self = super().__new__(cls, (float(t0), float(t1),
                                     tuple(tuple(p) for p in pairs)))
        self.cover = cover
        self.max_bound = dict(max_bound or {})
        self.reason = reason
        return self

    t0 = property(lambda self: self[0])
    t1 = property(lambda self: self[1])
    pairs = property(lambda self: self[2])

    def __repr__(self):
        return (f"ReachWindow(t0={self[0]:.4g}, t1={self[1]:.4g}, pairs="
                f"{list(self[2])}, cover={self.cover!r})")


@dataclass
class ReachBound:
    """The reach bound of `reach_bound` (an extension beyond the paper;
    docs page "Reachable tubes").

    Attributes
    ----------
    time : ndarray (K+1,)
        Uniform grid.
    bound : ndarray (K+1,)
        ``bound[k] >= ||e(t)||`` for every admissible disturbance, at
        ``t = time[k]`` and on both neighbouring steps (so its linear
        interpolation, and ``min(bound[k], bound[k+1])``, bound ||e|| between
        the nodes).
    step_bound : ndarray (K,)
        The bound on each step ``[time[k], time[k+1]]``.
    node_bound : ndarray (K+1,)
        The bound at the nodes alone.
    sound : ndarray of bool (K+1,)
        True where the bound holds for every admissible disturbance; False
        only inside `windows` that no sound cover reached.
    windows : list of ReachWindow
    covers : dict
        Per cover (``"tube"``, ``"mismatch"``, ``"trajectory"``), its
        bound on each step (nan where it was not computed).
    directions : ndarray (D, k)
        Output directions; `worst_direction` returns one of them.
    factor : float
        Covering factor of the directions (`covering_directions`).
    nominal : ApproximateSimulationResponse
        The run with w = 0 on the grid.
    cost : dict
        Seconds spent: ``"nominal_run"``, ``"tube"`` (stretches),
        ``"windows"``, ``"total"``.
    worst_index : ndarray of int (K+1,)
        Per node, the row of `directions` with the largest support.
    kind : str
        ``"reach"``.
    """

    time: np.ndarray
    bound: np.ndarray
    step_bound: np.ndarray
    node_bound: np.ndarray
    sound: np.ndarray
    windows: list
    covers: dict
    directions: np.ndarray
    factor: float
    nominal: object
    cost: dict
    worst_index: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    kind: str = "reach"

    @property
    def sound_everywhere(self):
        """True when the bound holds for every admissible disturbance at
        every time of the grid."""
        return bool(np.all(self.sound))

    @property
    def max_bound(self):
        """Largest value of `bound`."""
        return float(np.max(self.bound))

    def at(self, t):
        """The bound at the times ``t`` (any times in [0, T]): the step
        bound of the step holding t (at a node, the larger neighbour);
        Lemma R3 of the docs page "Reachable tubes" (an extension beyond
        the paper).

        Parameters
        ----------
        t : float or array_like

        Returns
        -------
        ndarray

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.hierarchy.reach import ReachBound
        >>> rb = ReachBound(np.array([0.0, 1.0, 2.0]), np.array([2., 3, 3]),
        ...                 np.array([2.0, 3.0]), np.array([1., 2, 3]),
        ...                 np.ones(3, bool), [], {}, np.eye(2), 1.0, None,
        ...                 {})
        >>> rb.at([0.5, 1.0, 1.5]).tolist()
        [2.0, 3.0, 3.0]
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        K = self.step_bound.size
        h = (self.time[-1] - self.time[0]) / K
        s = (t - self.time[0]) / h
        k = np.clip(np.floor(s).astype(int), 0, K - 1)
        out = self.step_bound[k].copy()
        node = np.isclose(s, np.round(s), rtol=0, atol=1e-9)
        kn = np.clip(np.round(s).astype(int), 0, K)
        out[node] = self.bound[kn[node]]
        return out

    def worst_direction(self, t):
        """The output direction zeta whose support is largest at the node
        nearest ``t`` (the adjoint's start lambda(t) = C' zeta of
        Proposition F1, to seed `falsify`; an extension beyond the paper).

        Parameters
        ----------
        t : float

        Returns
        -------
        ndarray (k,)
            A unit vector.

        Examples
        --------
        >>> import numpy as np
        >>> from ctrl_pwa.hierarchy.reach import ReachBound
        >>> rb = ReachBound(np.array([0.0, 1.0]), np.ones(2), np.ones(1),
        ...                 np.ones(2), np.ones(2, bool), [], {}, np.eye(2),
        ...                 1.0, None, {}, worst_index=np.array([0, 1]))
        >>> rb.worst_direction(0.9).tolist()
        [0.0, 1.0]
        """
        k = int(np.argmin(np.abs(self.time - float(t))))
        return self.directions[int(self.worst_index[k])].copy()

    def __repr__(self):
        return (f"ReachBound(max={self.max_bound:.6g}, sound="
                f"{self.sound_everywhere}, windows={len(self.windows)}, "
                f"K={self.step_bound.size})")


# ---------------------------------------------------------------------------
# pair data
# ---------------------------------------------------------------------------
class _Pair:
    """Affine closed-loop field of one pair in z = [x_1; x_2] (the same
    matrices as the closed loop of `ApproximateSimulation.simulate`)."""

    def __init__(self, asim, p):
        i, j = p
        con = asim.concrete
        K, L, R, Q = asim.interface.gains(p)
        A, B = np.asarray(con.As[i], float), np.asarray(con.Bs[i], float)
        F = np.asarray(asim.abstraction_modes.As[j], float)
        G = np.asarray(asim.abstraction_modes.Bs[j], float)
        self.pair = p
        self.A11 = A + B @ K
        self.A12 = B @ (Q + R @ L - K @ asim.P)
        self.B1u = B @ R
        self.off = np.asarray(asim.residual_offsets[i], float)
        self.A22 = F + G @ L
        self.G = G
        self.C = np.asarray(con.Cs[i], float)
        self.H = np.asarray(asim.abstraction_modes.Cs[j], float)
        J = asim.joint(i, j)
        # ||offset + w|| <= c_bound, and w = 0 in the nominal run: the
        # deviation input w lies in a ball of radius c_bound + ||offset||
        self.cbar = float(J.c_bound) + float(np.linalg.norm(self.off))
        reg = pair_region(asim.concrete_modes, asim.abstraction_modes, asim.P, p,
                          asim.abstraction_switching)
        n = self.A11.shape[0]
        self.E1 = np.asarray(reg.E, float)[:, :n]
        self.E2 = np.asarray(reg.E, float)[:, n:]
        self.f = np.asarray(reg.f, float)

    def key(self):
        return (self.A11, self.A12, self.B1u, self.off, self.A22, self.G,
                self.C, self.H, np.array([self.cbar]))

    def x2_key(self):
        return (self.A22, self.G, self.C, self.H)


def _same(xs, ys):
    return all(X.shape == Y.shape and np.max(np.abs(X - Y), initial=0.0)
               <= _SAME_RTOL * max(1.0, np.max(np.abs(Y), initial=0.0))
               for X, Y in zip(xs, ys))


def _classes(pairs):
    """Class id of each pair: pairs with equal (A'_p, B1_p, B2_p, offset,
    C, H, cbar) share one."""
    reps, cls = [], []
    for P in pairs:
        for c, R in enumerate(reps):
            if _same(P.key(), R.key()):
                cls.append(c)
                break
        else:
            reps.append(P)
            cls.append(len(reps) - 1)
    return cls, reps


class _Dyn:
    """exp(A h), A^2 and the norms the quadrature needs, for one A and h."""

    def __init__(self, A, h):
        self.A = A
        self.h = float(h)
        self.E = expm(A * h)
        self.A2 = A @ A
        nA = float(np.linalg.norm(A, 2))
        mu = float(np.max(np.linalg.eigvalsh(0.5 * (A + A.T))))
        self.kappa = math.exp(max(mu, 0.0) * h)         # sup ||e^{A s}||
        self.grow = math.exp(nA * h)                   # e^{||A|| h}
        self.nA = nA

    def r(self, nb0, nb1, na2):
        """cbar-free step support: int_0^h ||e^{A' s} b|| ds <= this
        (trapezoid of the norms plus the interpolation error, Lemma R1)."""
        h = self.h
        return h * 0.5 * (nb0 + nb1) + h ** 3 / 12.0 * self.kappa * na2


def _norms(b):
    return np.sqrt(np.einsum("ij,ij->j", b, b))


# ---------------------------------------------------------------------------
# the entry sets
# ---------------------------------------------------------------------------
class _Entry:
    """A set of deviations delta = x_1 - x_1,nominal: a point, an
    ellipsoid {Q^½ u : ||u|| <= 1}, or a box c + [-r, r]."""

    def __init__(self, kind, Q=None, c=None, r=None):
        self.kind, self.Q, self.c, self.r = kind, Q, c, r

    def support(self, b):
        if self.kind == "point":
            return np.zeros(b.shape[1])
        if self.kind == "ellipsoid":
            return np.sqrt(np.clip(np.einsum("ij,ik,kj->j", b, self.Q, b),
                                   0.0, None))
        return self.c @ b + self.r @ np.abs(b)


def _initial_entry(initial_set, n):
    if initial_set is None:
        return _Entry("point")
    try:
        kind, data = initial_set
    except (TypeError, ValueError):
        raise ReachError(
            "initial_set must be None, ('box', radii) or ('ellipsoid', Q) "
            f"(Q the shape matrix of {{x1_0 + Q^½ u : ||u|| <= 1}}), got "
            f"{initial_set!r}.") from None
    data = np.asarray(data, dtype=float)
    if kind == "box":
        r = data.reshape(-1)
        if r.shape != (n,) or np.any(r < 0) or not np.all(np.isfinite(r)):
            raise ReachError(f"initial_set: box radii must be {n} finite "
                             f"numbers >= 0, got {data!r}.")
        return _Entry("box", c=np.zeros(n), r=r)
    if kind == "ellipsoid":
        Q = data
        if Q.shape != (n, n) or not np.all(np.isfinite(Q)) or \
                not np.allclose(Q, Q.T) or \
                np.min(np.linalg.eigvalsh(0.5 * (Q + Q.T))) < 0:
            raise ReachError(f"initial_set: the ellipsoid's Q must be a "
                             f"symmetric PSD ({n}, {n}) matrix.")
        return _Entry("ellipsoid", Q=0.5 * (Q + Q.T))
    raise ReachError(f"initial_set kind must be 'box' or 'ellipsoid', got "
                     f"{kind!r}.")


def _box_from(hp, hm):
    """Box {-h(-e_i) <= delta_i <= h(e_i)} from coordinate supports."""
    return 0.5 * (hp - hm), np.maximum(0.5 * (hp + hm), 0.0)


# ---------------------------------------------------------------------------
# the engine
# ---------------------------------------------------------------------------
class _Run:
    """Nominal run on the grid and everything the sweeps share."""

    def __init__(self, asim, resp, grid, n_dirs):
        self.asim = asim
        self.resp = resp
        self.grid = grid
        self.K = grid.size - 1
        self.h = (grid[-1] - grid[0]) / self.K
        n, m = asim.concrete.nstates, asim.P.shape[1]
        self.n, self.m = n, m
        self.pairs = [_Pair(asim, p) for p in asim.pairs]
        self.index = {p: k for k, p in enumerate(asim.pairs)}
        self.cls, self.reps = _classes(self.pairs)
        t = np.asarray(resp.time, float)
        idx = np.searchsorted(t, grid, side="right") - 1
        idx = np.clip(idx, 0, t.size - 1)
        self.x1 = resp.x1[:, idx]
        self.x2 = resp.x2[:, idx]
        self.u = np.asarray(resp.inputs, float).reshape(-1, t.size)[:, idx]
        self.e0 = resp.error[:, idx]
        self.pnode = np.array([self.index[tuple(p)]
                               for p in resp.active_pairs[idx]])
        self.cnode = np.array([self.cls[p] for p in self.pnode])
        # derivatives of the nominal state and error at the nodes
        dx1 = np.empty_like(self.x1)
        dx2 = np.empty_like(self.x2)
        de = np.empty_like(self.e0)
        for k in range(self.K + 1):
            P = self.pairs[self.pnode[k]]
            dx1[:, k] = (P.A11 @ self.x1[:, k] + P.A12 @ self.x2[:, k]
                         + P.B1u @ self.u[:, k] + P.off)
            dx2[:, k] = P.A22 @ self.x2[:, k] + P.G @ self.u[:, k]
            de[:, k] = P.C @ dx1[:, k] - P.H @ dx2[:, k]
        self.dx1, self.dx2, self.de = dx1, dx2, de
        # nominal switches inside the steps: (step, time, pair after)
        self.sub = {}
        for sw in resp.switches:
            ts = float(sw.time)
            k = int(np.floor((ts - grid[0]) / self.h))
            if 0 <= k < self.K and grid[k] < ts < grid[k + 1]:
                self.sub.setdefault(k, []).append(
                    (ts, self.index[tuple(resp.pairs[sw.to_mode])]))
        self.sliding = np.zeros(self.K, bool)
        for iv in resp.sliding_intervals:
            a, b = float(iv[0]), float(iv[1])
            ka = max(int(np.floor((a - grid[0]) / self.h)), 0)
            kb = min(int(np.ceil((b - grid[0]) / self.h)), self.K)
            self.sliding[ka:kb] = True
        # directions
        k_out = self.e0.shape[0]
        self.Z, self.cos = covering_directions(k_out, n_dirs)
        rows = []
        for P in self.pairs:
            for r in P.E1:
                if np.any(r != 0) and not any(np.array_equal(r, q)
                                              for q in rows):
                    rows.append(r)
        self.facets = np.array(rows).reshape(-1, n)
        for P in self.pairs:
            P.rows = []
            for e1, e2, f in zip(P.E1, P.E2, P.f):
                j = -1
                if np.any(e1 != 0):
                    j = int(np.flatnonzero(np.all(self.facets == e1,
                                                  axis=1))[0])
                P.rows.append((j, e2, float(f)))
        self.cls_arr = np.array(self.cls)
        self.dyn = {}

    def dyn_of(self, c, h=None):
        h = self.h if h is None else float(h)
        key = (c, round(h / self.h, 12))
        D = self.dyn.get(key)
        if D is None:
            D = _Dyn(self.reps[c].A11, h)
            self.dyn[key] = D
        return D

    # -- the direction set of one reference class -------------------------
    def directions(self, classes):
        """Columns: outputs C' zeta, derivatives A_c' C' zeta per class c,
        +e_i, -e_i, facet rows, +-A_c' facet rows per class c."""
        n = self.n
        C = self.reps[classes[0]].C
        out = C.T @ self.Z.T
        blocks = [out]
        self.sl = {"out": slice(0, out.shape[1])}
        pos = out.shape[1]
        for c in classes:
            A = self.reps[c].A11
            blocks.append(A.T @ out)
            self.sl[("der", c)] = slice(pos, pos + out.shape[1])
            pos += out.shape[1]
        I = np.eye(n)
        blocks += [I, -I]
        self.sl["e+"] = slice(pos, pos + n)
        self.sl["e-"] = slice(pos + n, pos + 2 * n)
        pos += 2 * n
        F = self.facets.T
        blocks.append(F)
        self.sl["fac"] = slice(pos, pos + F.shape[1])
        pos += F.shape[1]
        for c in classes:
            AF = self.reps[c].A11.T @ F
            blocks += [AF, -AF]
            self.sl[("facA", c)] = slice(pos, pos + F.shape[1])
            self.sl[("facA-", c)] = slice(pos + F.shape[1],
                                          pos + 2 * F.shape[1])
            pos += 2 * F.shape[1]
        return np.hstack(blocks)


def _node_values(run, k, H, c, sl):
    """Bound at node k from its supports H (D,) for reference class c:
    (B, worst, X, rho, box c, box r, facet values)."""
    s = run.Z @ run.e0[:, k] + H[sl["out"]]
    w = int(np.argmax(s))
    B = max(float(s[w]), 0.0) / run.cos
    X = max(float(np.max(H[sl[("der", c)]])), 0.0) / run.cos
    hp, hm = H[sl["e+"]], H[sl["e-"]]
    rho = float(np.linalg.norm(np.maximum(np.maximum(hp, hm), 0.0)))
    bc, br = _box_from(hp, hm)
    return B, w, X, rho, bc, br


def _reach_matrix(run, sup, ks):
    """Which pairs no facet row separates from the tube on the steps ks:
    ``sup[l, r]`` bounds E1_r x_1 on step ks[l] (without the x_2 part);
    returns bool (len(ks), npairs) (Lemma R4)."""
    ks = np.asarray(ks, dtype=int)
    x2a, x2b = run.x2[:, ks], run.x2[:, ks + 1]
    v2 = run.h * 2.0 * np.maximum(np.linalg.norm(run.dx2[:, ks], axis=0),
                                  np.linalg.norm(run.dx2[:, ks + 1], axis=0))
    out = np.ones((ks.size, len(run.pairs)), bool)
    for q, P in enumerate(run.pairs):
        sep = np.zeros(ks.size, bool)
        for j, e2, f in P.rows:
            x2p = np.maximum(e2 @ x2a, e2 @ x2b) + np.linalg.norm(e2) * v2
            val = (sup[:, j] if j >= 0 else 0.0) + x2p
            sep |= val < f - _STRICT * max(1.0, abs(f))
        out[:, q] = ~sep
    return out


def _stretch(run, k0, entry, out):
    """Exact tube from node k0 with class c = class(nominal at k0) and the
    entry set; fills ``out`` up to the first step where another class is
    reachable and returns that step (K if none)."""
    c = int(run.cnode[k0])
    cls = [c]
    dirs = run.directions(cls)
    sl = dict(run.sl)
    D = run.dyn_of(c)
    cbar = run.reps[c].cbar
    L = run.K - k0
    Hs = np.empty((L + 1, dirs.shape[1]))
    b = dirs.copy()
    nb = _norms(b)
    acc = np.zeros(dirs.shape[1])
    ET, A2T = D.E.T, D.A2.T
    Hs[0] = entry.support(b)
    for j in range(L):
        b1 = ET @ b
        nb1 = _norms(b1)
        acc += cbar * D.r(nb, nb1, _norms(A2T @ b))
        Hs[j + 1] = acc + entry.support(b1)
        b, nb = b1, nb1
    C = run.reps[c].C
    nC = float(np.linalg.norm(C, 2))
    nCA = float(np.linalg.norm(C @ run.reps[c].A11, 2))
    ks = np.arange(k0, k0 + L + 1)
    S = Hs[:, sl["out"]] + (run.Z @ run.e0[:, ks]).T
    worst = np.argmax(S, axis=1)
    B = np.maximum(S[np.arange(S.shape[0]), worst], 0.0) / run.cos
    X = np.maximum(np.max(Hs[:, sl[("der", c)]], axis=1), 0.0) / run.cos
    hp, hm = Hs[:, sl["e+"]], Hs[:, sl["e-"]]
    rho = np.linalg.norm(np.maximum(np.maximum(hp, hm), 0.0), axis=1)
    # facet rows over each step (Lemma R4)
    F = run.facets
    vals = (F @ run.x1[:, ks]).T + Hs[:, sl["fac"]]
    dF = (F @ run.dx1[:, ks]).T
    nom = np.maximum(np.abs(dF[:-1]), np.abs(dF[1:])) + np.abs(dF[1:] - dF[:-1])
    hA = np.maximum(np.maximum(Hs[:-1, sl[("facA", c)]],
                               Hs[:-1, sl[("facA-", c)]]), 0.0)
    var = (D.grow - 1.0) * rho[:-1] + cbar * D.h * D.grow
    nF = np.linalg.norm(F, axis=1)
    nAF = np.linalg.norm(F @ run.reps[c].A11, axis=1)
    G = nom + hA + var[:, None] * nAF[None, :] + cbar * nF[None, :]
    sup = 0.5 * (vals[:-1] + vals[1:] + D.h * G)
    R = _reach_matrix(run, sup, ks[:-1])
    other = R & (run.cls_arr[None, :] != c)
    bad = np.flatnonzero(np.any(other, axis=1))
    nst = int(bad[0]) if bad.size else L
    kend = k0 + nst
    de = np.linalg.norm(run.de[:, ks], axis=0)
    dde = np.linalg.norm(np.diff(run.de[:, ks], axis=1), axis=0)
    Gs = (np.maximum(de[:-1], de[1:]) + dde + X[:-1] + nCA * var + nC * cbar)
    step = 0.5 * (B[:-1] + B[1:] + D.h * Gs)
    out["tube"][k0:kend] = step[:nst]
    out["node"][k0:kend + 1] = B[:nst + 1]
    out["worst"][k0:kend + 1] = worst[:nst + 1]
    out["sound"][k0:kend] = True
    bc, br = _box_from(hp[nst], hm[nst])
    return kend, _Entry("box", c=bc, r=br), Hs[nst], sl


def _vertices(n):
    if n <= 12:
        g = np.array(np.meshgrid(*([[-1.0, 1.0]] * n), indexing="ij"))
        return g.reshape(n, -1)
    return None


def _box_sup_norm(M, centre, r, V):
    """sup over the box centre + [-r, r] of ||M x + 0|| (vertices, or the
    triangle inequality in high dimension)."""
    if V is None:
        return float(np.linalg.norm(M @ centre)
                     + np.sum(np.linalg.norm(M, axis=0) * r))
    X = centre[:, None] + r[:, None] * V
    return float(np.max(np.linalg.norm(M @ X, axis=0)))


def _clip(P, centre, r, margin):
    """The box centre + [-r, r] clipped by the cell's rows that bound one
    coordinate (E1 row = alpha e_i, no x_2 part), widened by margin; None
    when empty."""
    lo, hi = centre - r, centre + r
    for e1, e2, f in zip(P.E1, P.E2, P.f):
        nz = np.flatnonzero(e1)
        if nz.size != 1 or np.any(e2):
            continue
        i = int(nz[0])
        a = float(e1[i])
        if a > 0:
            lo[i] = max(lo[i], f / a - margin)
        else:
            hi[i] = min(hi[i], f / a + margin)
    if np.any(lo > hi):
        return None
    return 0.5 * (lo + hi), 0.5 * (hi - lo)


def _hv(entries, b, nb):
    """Support of {0} and the sets {dA x + dc : x in box} + ball(eps) in
    the directions b (columns); Lemma R6."""
    h = np.zeros(b.shape[1])
    for dA, wc, rr, eps in entries:
        h = np.maximum(h, wc @ b + rr @ np.abs(dA.T @ b) + eps * nb)
    return h


def _window(run, kw, entry, out, use_mismatch, tb, cert, max_steps):
    """Cover the window that starts at node kw; returns (exit node or K,
    entry box at the exit)."""
    n = run.n
    cls_all = sorted(set(run.cls))
    c0 = int(run.cnode[kw])
    dirs = run.directions([c0] + [c for c in cls_all if c != c0])
    sl = dict(run.sl)
    V = _vertices(n)
    subs = []                     # per step: [(Dyn, )], radius
    H = entry.support(dirs)
    vals = _node_values(run, kw, H, c0, sl)
    out["node"][kw], out["worst"][kw] = vals[0], vals[1]
    # trajectory cover: S at the entry, sup over the box (x_2 nominal)
    beta = None
    if tb is not None:
        bc, br = vals[4], vals[5]
        x1c = run.x1[:, kw] + bc
        om = np.concatenate([x1c - run.asim.P @ run.x2[:, kw],
                             run.x2[:, kw]])
        if V is not None:
            X = om[:, None] + np.vstack([br[:, None] * V,
                                         np.zeros((run.m, V.shape[1]))])
            beta = float(np.max(_bounds.storage(
                cert, cert.pairs[0], X)))
        else:
            Rf = cert.factor(cert.pairs[0])
            beta = float(_bounds.storage(cert, cert.pairs[0], om)
                         + np.sum(np.linalg.norm(Rf[:, :n], axis=0) * br))
        sqm = float(tb.sqrt_m)
    beta_prev = beta
    mismatch_ok, reason = use_mismatch, ""
    k = kw
    reach_union = set()
    while k < run.K:
        Bk, wk, Xk, rk, bc, br = vals
        ref = [(run.grid[k], int(run.cnode[k]))]
        for ts, q in run.sub.get(k, []):
            ref.append((ts, run.cls[q]))
        ends = [t for t, _ in ref[1:]] + [run.grid[k + 1]]
        pieces = [(run.dyn_of(c, te - ts), c) for (ts, c), te in
                  zip(ref, ends)]
        Dm = max((d for d, _ in pieces), key=lambda d: d.nA)
        D0 = run.dyn_of(pieces[0][1])
        # enclosure of the step: box at node k, widened by eta + nu
        nu = run.h * (float(np.max(np.linalg.norm(run.dx1[:, k:k + 2],
                                                  axis=0)))
                      + float(np.linalg.norm(run.dx1[:, k + 1]
                                             - run.dx1[:, k])))
        cmax = max(P.cbar for P in run.pairs)
        eta0 = (D0.grow - 1.0) * rk + run.h * D0.grow * cmax
        mu, R = 0.0, list(range(len(run.pairs)))
        if use_mismatch and not mismatch_ok:
            # only the trajectory cover is left, to the end
            reach_union |= _beta_tail(run, tb, cert, k, beta, sqm, out)
            k = run.K
            break
        for _ in range(len(run.pairs) + 1):
            eta = eta0 + run.h * D0.grow * mu
            marg = eta + nu
            F = run.facets
            sup = F @ (run.x1[:, k] + bc) + np.abs(F) @ br \
                + np.linalg.norm(F, axis=1) * marg
            R_new = list(np.flatnonzero(
                _reach_matrix(run, sup[None, :], [k])[0]))
            if not mismatch_ok:
                break
            mu_new, Lmax = 0.0, 0.0
            vd = [[] for _ in pieces]
            for q in R_new:
                P = run.pairs[q]
                for pi, (_, c) in enumerate(pieces):
                    if run.cls[q] == c:
                        continue
                    Rp = run.reps[c]
                    dA = P.A11 - Rp.A11
                    Lq = float(np.linalg.norm(dA, 2))
                    Lmax = max(Lmax, Lq)
                    for e in (k, k + 1):
                        cl = _clip(P, run.x1[:, e] + bc, br.copy(), marg)
                        if cl is None:
                            continue
                        dc = ((P.A12 - Rp.A12) @ run.x2[:, e]
                              + (P.B1u - Rp.B1u) @ run.u[:, e]
                              + (P.off - Rp.off))
                        ctr, rr = cl
                        X = (ctr[:, None] + rr[:, None] * V
                             if V is not None else ctr[:, None])
                        M = float(np.max(np.linalg.norm(dA @ X + dc[:, None],
                                                        axis=0)))
                        if V is None:
                            M += float(np.sum(np.linalg.norm(dA, axis=0)
                                              * rr))
                        mu_new = max(mu_new, M + Lq * (eta0 + nu))
                        vd[pi].append((dA, dA @ ctr + dc, rr, Lq))
            den = 1.0 - Lmax * run.h * D0.grow
            if den <= 0:
                mismatch_ok, reason = False, "step too long for the mismatch"
                break
            mu_new = mu_new / den
            stable = set(R_new) <= set(R) and mu_new <= mu * (1 + 1e-12)
            R, mu = R_new, max(mu, mu_new)
            if stable:
                break
        else:
            if mismatch_ok:
                mismatch_ok, reason = False, "no fixed point of the mismatch"
        R = R_new
        pr = [run.pairs[q] for q in R]
        if mismatch_ok:
            if run.sliding[k]:
                mismatch_ok, reason = False, "the nominal run slides"
            elif any(not _same(P.x2_key(), pr[0].x2_key()) for P in pr):
                mismatch_ok, reason = (False, "x_2 or the output maps differ "
                                       "between the reachable pairs")
            elif k - kw >= max_steps:
                mismatch_ok, reason = False, "max_window reached"
        if use_mismatch and not mismatch_ok and beta is None:
            # nothing sound remains: continue the tube along the nominal
            # pairs, unsound
            use_mismatch, mismatch_ok = False, True
        if not mismatch_ok:
            R = list(range(len(run.pairs)))
            pr = run.pairs
            mu = 0.0 if not use_mismatch else mu
        reach_union |= {run.pairs[q].pair for q in R}
        cbar_s = max(P.cbar for P in pr)
        radius = cbar_s + (mu if use_mismatch else 0.0)
        if use_mismatch and mismatch_ok:
            # the mismatch as a structured input: v in the image of the
            # box under each pair's (Delta A, Delta c), plus a ball
            marg = eta0 + run.h * D0.grow * mu + nu
            vds = [[(dA, wc, rr, Lq * marg) for dA, wc, rr, Lq in ent]
                   for ent in vd]
            subs.append((pieces, cbar_s, vds, mu))
        else:
            subs.append((pieces, radius, [[] for _ in pieces], 0.0))
        if use_mismatch and not mismatch_ok:
            reach_union |= _beta_tail(run, tb, cert, k, beta, sqm, out)
            k = run.K
            break
        # supports at node k+1: one backward sweep over the window
        b = dirs.copy()
        acc = np.zeros(dirs.shape[1])
        for pieces_s, rad, vds, mu_s in reversed(subs):
            for pi in range(len(pieces_s) - 1, -1, -1):
                Dp = pieces_s[pi][0]
                b1 = Dp.E.T @ b
                nb, nb1 = _norms(b), _norms(b1)
                na2 = _norms(Dp.A2.T @ b)
                acc += rad * Dp.r(nb, nb1, na2)
                if vds[pi]:
                    acc += (0.5 * Dp.h * (_hv(vds[pi], b, nb)
                                          + _hv(vds[pi], b1, nb1))
                            + Dp.h ** 3 / 12.0 * Dp.kappa * mu_s * na2)
                b = b1
        H1 = acc + entry.support(b)
        c1 = int(run.cnode[k + 1])
        vals1 = _node_values(run, k + 1, H1, c1, sl)
        out["node"][k + 1], out["worst"][k + 1] = vals1[0], vals1[1]
        # the cover's step bound (Lemma R3 with the mismatch as input)
        C = pr[0].C
        nC = float(np.linalg.norm(C, 2))
        nCA = max(float(np.linalg.norm(C @ run.reps[c].A11, 2))
                  for _, c in pieces)
        Xs = max(max(float(np.max(H[sl[("der", c)]])), 0.0) / run.cos
                 for _, c in pieces)
        de = np.linalg.norm(run.de[:, k:k + 2], axis=0)
        G = (max(de) + float(np.linalg.norm(run.de[:, k + 1] - run.de[:, k]))
             + Xs + nCA * (eta0 + run.h * D0.grow * mu) + nC * radius)
        val = 0.5 * (Bk + vals1[0] + run.h * G)
        key = "mismatch" if use_mismatch else "tube"
        if use_mismatch and not mismatch_ok:
            key = None
        if key is not None:
            out[key][k] = val
        out["sound"][k] = bool(use_mismatch and mismatch_ok)
        out["inwin"][k] = True
        if beta is not None:
            prb = _beta_pairs(run, cert, k, beta, beta_prev, pr)
            beta_prev = beta
            beta = _beta_step(run, tb, prb, k, beta, sqm, out)
            out["sound"][k] = True
            if use_mismatch and mismatch_ok and val > _GIVE_UP * max(
                    out["trajectory"][k], 0.0):
                # the mismatch cover grows past the comparison bound: it
                # only costs from here on (measured: it diverges on Case 2)
                mismatch_ok = False
                reason = "the mismatch cover exceeded the trajectory cover"
        # exit: only the nominal class reachable, no nominal switch inside
        k += 1
        H, vals = H1, vals1
        if (mismatch_ok and use_mismatch or not use_mismatch) and \
                all(run.cls[q] == c1 for q in R) and (k - 1) not in run.sub:
            break
    win = dict(t0=run.grid[kw], t1=run.grid[k], pairs=sorted(reach_union),
               reason=reason)
    _, _, _, _, bc, br = vals
    return k, _Entry("box", c=bc, r=br), win


def _beta_mask(run, cert, ks, b):
    """Which pairs' cells meet the enclosure {S <= b_l} (x_2 nominal) on
    the steps ks (bool (len(ks), npairs)); Lemma R6."""
    data = run.__dict__.get("_ell")
    if data is None:
        p0 = cert.pairs[0]
        M = np.asarray(cert.M[p0], float)
        n, N = run.n, run.n + run.m
        Ai = np.linalg.inv(M[:n, :n])
        Bm, Cm = M[:n, n:N], M[n:N, n:N]
        ml = float(cert.m[p0]) if cert.lifted[p0] else 0.0
        F = run.facets
        sF = np.sqrt(np.einsum("ij,jk,ik->i", F, Ai, F))
        kP = float(np.linalg.norm(run.asim.P, 2) + np.linalg.norm(Ai @ Bm, 2))
        data = (Ai, Bm, Cm, ml, sF, kP)
        run._ell = data
    Ai, Bm, Cm, ml, sF, kP = data
    ks = np.asarray(ks, dtype=int)
    b = np.asarray(b, dtype=float)
    F = run.facets
    sup = np.full((ks.size, F.shape[0]), -np.inf)
    for e in (ks, ks + 1):
        x2 = run.x2[:, e]
        g = Bm @ x2
        xc = run.asim.P @ x2 - Ai @ g
        r2 = (b * b - ml - np.einsum("it,ij,jt->t", x2, Cm, x2)
              + np.einsum("it,ij,jt->t", g, Ai, g))
        sup = np.maximum(sup, (F @ xc).T + np.sqrt(np.clip(r2, 0.0, None))[
            :, None] * sF[None, :])
    nu = run.h * 2.0 * np.maximum(np.linalg.norm(run.dx2[:, ks], axis=0),
                                  np.linalg.norm(run.dx2[:, ks + 1], axis=0))
    sup = sup + (nu * kP)[:, None] * np.linalg.norm(F, axis=1)[None, :]
    return _reach_matrix(run, sup, ks)


def _beta_pairs(run, cert, k, beta, beta_prev, pairs=None):
    """The pairs (among ``pairs``, default all) whose cells meet the
    enclosure {S <= max(beta, beta_prev)} on step k."""
    pairs = run.pairs if pairs is None else pairs
    R = _beta_mask(run, cert, [k], [max(beta, beta_prev)])[0]
    return [P for P in pairs if R[run.index[P.pair]]]


def _rates(run, tb):
    """Per pair, (lambda_p / 2, d_p at every node) of the comparison
    bound (`TrajectoryBound.rate` at beta = sqrt(m) and sqrt(m) + 1)."""
    cache = run.__dict__.get("_rates")
    if cache is not None and cache[0] is tb:
        return cache[1]
    sqm = float(tb.sqrt_m)
    res = {}
    for P in run.pairs:
        d = np.array([tb.rate(P.pair, sqm, run.x2[:, k], run.u[:, k])
                      for k in range(run.K + 1)])
        a = d[0] - tb.rate(P.pair, sqm + 1.0, run.x2[:, 0], run.u[:, 0])
        res[P.pair] = (float(a), d)
    run._rates = (tb, res)
    return res


def _beta_tail(run, tb, cert, k0, beta0, sqm, out):
    """The comparison bound from node k0 to the end, over the pairs the
    enclosure {S <= beta} can meet; each pass re-selects the pairs with
    the previous (sound) beta, so every pass is sound (Lemma R6)."""
    rates = _rates(run, tb)
    ks = np.arange(k0, run.K)
    mask = np.ones((ks.size, len(run.pairs)), bool)
    h = run.h
    for _ in range(3):
        a = np.full(ks.size, np.inf)
        d = np.zeros(ks.size)
        for q, P in enumerate(run.pairs):
            ap, dp = rates[P.pair]
            d0, d1 = dp[ks], dp[ks + 1]
            dq = np.maximum(d0, d1) + np.abs(d1 - d0)
            a = np.where(mask[:, q], np.minimum(a, ap), a)
            d = np.where(mask[:, q], np.maximum(d, dq), d)
        beta = np.empty(ks.size + 1)
        beta[0] = beta0
        ex = np.exp(-a * h)
        g = d * (-np.expm1(-a * h)) / a
        for j in range(ks.size):
            beta[j + 1] = sqm + (beta[j] - sqm) * ex[j] + g[j]
        bstep = np.maximum(beta[:-1], beta[1:])
        new = _beta_mask(run, cert, ks, bstep) & mask
        if np.array_equal(new, mask):
            break
        mask = new
    out["trajectory"][k0:] = bstep
    out["sound"][k0:] = True
    out["inwin"][k0:] = True
    return {run.pairs[q].pair for q in np.flatnonzero(np.any(mask, axis=0))}


def _beta_step(run, tb, pr, k, beta, sqm, out):
    """One step of the restarted comparison bound (Lemma R6): the
    smallest rate and the largest d_p over the reachable pairs, d_p taken
    at both ends plus its change (the known signals at the grid's
    resolution)."""
    a, d = math.inf, 0.0
    for P in pr:
        dd = []
        for e in (k, k + 1):
            d_e = tb.rate(P.pair, sqm, run.x2[:, e], run.u[:, e])
            a = min(a, d_e - tb.rate(P.pair, sqm + 1.0, run.x2[:, e],
                                     run.u[:, e]))
            dd.append(d_e)
        d = max(d, max(dd) + abs(dd[1] - dd[0]))
    beta1 = (sqm + (beta - sqm) * math.exp(-a * run.h)
             + d * (-math.expm1(-a * run.h)) / a)
    out["trajectory"][k] = max(beta, beta1)
    return beta1


def reach_bound(asim, T, x1_0, x2_0, ubar, *, dt=None, n_dirs=64,
                initial_set=None, certificate=None, decay=None,
                covers=COVERS, max_window=None, **solver_opts):
    """A bound on ||e(t)|| for every admissible disturbance, exact along
    the nominal pairs and sound across switching (an extension beyond the
    paper; docs page "Reachable tubes").  Usually called as
    `ApproximateSimulation.reach_bound`.

    Parameters
    ----------
    asim : ApproximateSimulation
    T : float
        Final time.
    x1_0, x2_0 : array_like
        Initial states (x1_0 the centre of ``initial_set``).
    ubar : callable, array_like or (timepts, values)
        The plan u~_2.
    dt : float, optional
        Grid step (default 0.005, or T / 400 if smaller); the grid is
        uniform with ``ceil(T / dt)`` steps.
    n_dirs : int
        Output directions (`covering_directions`).
    initial_set : None, ("box", radii) or ("ellipsoid", Q)
        Set of x1_0 around the given point: ``x1_0 + [-r, r]`` or
        ``{x1_0 + Q^½ u : ||u|| <= 1}``; default the point.
    certificate : Certificate, optional
        For the nominal run and the trajectory cover; default the object's.
    decay : PairDecay, optional
        Per-pair rates for the trajectory cover (`pair_decay_rates`).
    covers : sequence of str
        Window covers to use, from `COVERS`; ``()`` leaves the windows
        uncovered (``sound`` False there, the bound there is the tube along
        the nominal pairs).
    max_window : float, optional
        Longest window (seconds) the mismatch cover follows before it
        gives up (default: no limit).
    **solver_opts
        Passed to `ApproximateSimulation.simulate` for the nominal run.

    Returns
    -------
    ReachBound

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> rb = asim.reach_bound(2.0, case.x1_0, case.x2_0, case.ubar, dt=0.01)
    >>> rb.kind, rb.sound_everywhere, rb.windows
    ('reach', True, [])
    >>> r = asim.simulate(rb.time, case.x1_0, case.x2_0, case.ubar,
    ...                   disturbance=case.disturbance)
    >>> bool(np.all(r.error_norm <= rb.at(r.time)))
    True
    """
    t_all = _time.perf_counter()
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ReachError(f"T must be a final time > 0, got {T!r}.") from None
    if not (np.isfinite(T) and T > 0):
        raise ReachError(f"T must be a final time > 0, got {T!r}.")
    if dt is None:
        dt = min(0.005, T / 400.0)
    dt = float(dt)
    if not (np.isfinite(dt) and 0 < dt <= T):
        raise ReachError(f"dt must be in (0, T], got {dt!r}.")
    n_dirs = int(n_dirs)
    unknown = [c for c in covers if c not in COVERS]
    if unknown:
        raise ReachError(f"covers must be taken from {COVERS}, got "
                         f"{unknown}.")
    n = asim.concrete.nstates
    entry = _initial_entry(initial_set, n)
    cert = asim.resolve_certificate(certificate)
    K = int(math.ceil(T / dt - 1e-12))
    grid = np.linspace(0.0, T, K + 1)
    t0 = _time.perf_counter()
    resp = asim.simulate(grid, x1_0, x2_0, ubar, certificate=cert,
                         **solver_opts)
    t_run = _time.perf_counter() - t0
    if float(resp.time[-1]) < T * (1 - 1e-12):
        raise ReachError(f"the nominal run stopped at t = {resp.time[-1]:.6g} "
                         f"< T = {T:.6g} ({resp.status}).")
    run = _Run(asim, resp, grid, n_dirs)
    tb = None
    if "trajectory" in covers:
        if decay is not None:
            tb = decay.trajectory_bound()
        elif getattr(cert, "pair_lam", None) is not None:
            tb = PairTrajectoryBound(cert)
        else:
            tb = asim.trajectory_bound_of(cert)
    use_mismatch = "mismatch" in covers
    max_steps = (K + 1 if max_window is None
                 else max(int(math.ceil(float(max_window) / run.h)), 1))
    nan = np.full(K, np.nan)
    out = dict(tube=nan.copy(), mismatch=nan.copy(), trajectory=nan.copy(),
               node=np.zeros(K + 1), worst=np.zeros(K + 1, int),
               sound=np.zeros(K, bool),
               inwin=np.zeros(K, bool))
    windows = []
    t_tube = t_win = 0.0
    k = 0
    while k < K:
        ts = _time.perf_counter()
        kend, box, _, _ = _stretch(run, k, entry, out)
        t_tube += _time.perf_counter() - ts
        if kend >= K:
            break
        ts = _time.perf_counter()
        k, entry, win = _window(run, kend, box, out, use_mismatch, tb, cert,
                                max_steps)
        t_win += _time.perf_counter() - ts
        windows.append(win)
    # combine the covers on each step
    step = np.full(K, np.inf)
    for key in ("tube", "mismatch", "trajectory"):
        v = out[key]
        ok = np.isfinite(v)
        step[ok] = np.minimum(step[ok], v[ok])
    sound_step = out["sound"]
    # an uncovered window keeps the tube along the nominal pairs (unsound)
    bad = ~np.isfinite(step)
    if np.any(bad):
        raise ReachError("internal: a step got no bound.")  # pragma: no cover
    bound = np.empty(K + 1)
    bound[0], bound[-1] = step[0], step[-1]
    bound[1:-1] = np.maximum(step[:-1], step[1:])
    sound = np.ones(K + 1, bool)
    sound[:-1] &= sound_step
    sound[1:] &= sound_step
    wins = []
    for w in windows:
        ka = int(round(w["t0"] / run.h))
        kb = max(int(round(w["t1"] / run.h)), ka + 1)
        mb = {c: (float(np.nanmax(out[c][ka:kb]))
                  if np.any(np.isfinite(out[c][ka:kb])) else math.nan)
              for c in ("mismatch", "trajectory", "tube")}
        best = None
        if np.all(sound_step[ka:kb]):
            kp = ka + int(np.argmax(step[ka:kb]))
            cand = {c: out[c][kp] for c in ("mismatch", "trajectory")
                    if np.isfinite(out[c][kp])}
            best = min(cand, key=cand.get) if cand else None
        wins.append(ReachWindow(w["t0"], w["t1"], w["pairs"], cover=best,
                                max_bound=mb, reason=w["reason"]))
    cost = dict(nominal_run=t_run, tube=t_tube, windows=t_win,
                total=_time.perf_counter() - t_all)
    covers_out = {c: out[c] for c in ("tube", "mismatch", "trajectory")}
    return ReachBound(time=grid, bound=bound, step_bound=step,
                      node_bound=out["node"], sound=sound, windows=wins,
                      covers=covers_out, directions=run.Z, factor=run.cos,
                      nominal=resp, cost=cost, worst_index=out["worst"])


# ---------------------------------------------------------------------------
# the reach bound as planning margins
# ---------------------------------------------------------------------------
@dataclass
class ReachMargins:
    """The reach bound along a piecewise-constant plan, as the margins of
    ``plan(..., margin="reach")`` (`reach_margins`; an extension beyond the
    paper, docs page "Planning with a guarantee").

    Attributes
    ----------
    reach : ReachBound
        The bound itself, on a grid that refines the plan's intervals.
    at_times : ndarray
        The bound at the requested times (``inf`` where it is not sound;
        ``at_T`` at T).
    per_interval : ndarray (steps,)
        The largest step bound over each plan interval (``inf`` on an
        interval with an unsound step): ||e(t)|| stays below it for every t
        of the interval and every admissible disturbance.
    at_T : float
        The bound at T itself: the node bound there (no between-sample
        margin) when the last step lies in an exact stretch, the step bound
        when it lies in a covered window, ``inf`` when it is not sound.
    sound : bool
        The reach bound is sound on the whole horizon.
    """

    reach: ReachBound
    at_times: np.ndarray
    per_interval: np.ndarray
    at_T: float
    sound: bool


def reach_margins(asim, T, x1_0, x2_0, ubar, steps, times=None, *, dt=None,
                  **options):
    """The reach bound along a plan of ``steps`` equal intervals on [0, T],
    reduced to the margins the planner needs: per interval, at T and at
    given times (an extension beyond the paper: the planning iteration of
    the docs page "Planning with a guarantee" with the bound of the page
    "Reachable tubes" in place of the comparison bound of D9).

    The grid of `reach_bound` is the plan's grid refined ``r`` times, with
    ``r`` the smallest integer for which the step ``T / (steps r)`` is at
    most ``dt`` (default 0.005), so every plan interval is a union of whole
    steps and its margin is the largest step bound in it (Lemma R3).
    Unsound steps (windows no cover reached) give ``inf``.

    Parameters
    ----------
    asim : ApproximateSimulation
    T : float
        Horizon of the plan.
    x1_0, x2_0 : array_like
        Initial states.
    ubar : callable or (timepts, values)
        The plan u~_2.
    steps : int
        Number of plan intervals.
    times : array_like, optional
        Times at which the bound is also wanted (``at_times``).
    dt : float, optional
        Largest grid step (default 0.005).
    **options
        Passed to `reach_bound` (``n_dirs``, ``initial_set``,
        ``certificate``, ``decay``, ``covers``, ``max_window``, solver
        options).

    Returns
    -------
    ReachMargins

    Examples
    --------
    >>> import numpy as np, ctrl_pwa as cp
    >>> from ctrl_pwa.hierarchy.reach import reach_margins
    >>> case = cp.cases.case1()
    >>> asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
    ...                                 K=case.K, L=case.L)
    >>> cert = asim.certify(lam=1.0)
    >>> m = reach_margins(asim, 2.0, case.x1_0, case.x2_0, case.ubar, 4,
    ...                   dt=0.02)
    >>> m.per_interval.shape, m.sound, m.reach.step_bound.size
    ((4,), True, 100)
    >>> bool(m.at_T <= m.per_interval[-1])
    True
    """
    try:
        steps = int(steps)
    except (TypeError, ValueError):
        raise ReachError(f"steps must be a number of plan intervals >= 1, "
                         f"got {steps!r}.") from None
    if steps < 1:
        raise ReachError(f"steps must be a number of plan intervals >= 1, "
                         f"got {steps}.")
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ReachError(f"T must be a final time > 0, got {T!r}.") from None
    if not (np.isfinite(T) and T > 0):
        raise ReachError(f"T must be a final time > 0, got {T!r}.")
    dmax = 0.005 if dt is None else float(dt)
    if not (np.isfinite(dmax) and dmax > 0):
        raise ReachError(f"dt must be a step > 0, got {dt!r}.")
    h = T / steps
    r = max(int(math.ceil(h / dmax - 1e-9)), 1)
    rb = reach_bound(asim, T, x1_0, x2_0, ubar, dt=h / r, **options)
    K = rb.step_bound.size
    if K != steps * r:                                  # pragma: no cover
        raise ReachError(f"internal: the grid has {K} steps, expected "
                         f"{steps * r}.")
    ok = rb.sound[:-1] | rb.sound[1:]        # node k sound => step k sound
    sb = np.where(ok, rb.step_bound, np.inf)
    per = sb.reshape(steps, r).max(axis=1)
    tube_last = bool(np.isfinite(rb.covers["tube"][-1]))
    if not ok[-1]:
        at_T = math.inf
    elif tube_last and bool(rb.sound[-1]):
        at_T = float(rb.node_bound[-1])
    else:
        at_T = float(rb.step_bound[-1])
    at = np.zeros(0)
    if times is not None:
        t = np.asarray(times, dtype=float).reshape(-1)
        at = rb.at(t)
        hs = T / K
        s = t / hs
        k = np.clip(np.floor(s).astype(int), 0, K - 1)
        good = ok[k].copy()
        node = np.isclose(s, np.round(s), rtol=0, atol=1e-9)
        kn = np.clip(np.round(s).astype(int), 0, K)
        good[node] = (ok[np.clip(kn[node] - 1, 0, K - 1)]
                      & ok[np.clip(kn[node], 0, K - 1)])
        at = np.where(good, at, np.inf)
        # at T itself the node bound holds (no between-sample margin)
        at = np.where(np.isclose(t, T, rtol=0, atol=1e-9 * T),
                      np.minimum(at, at_T), at)
    return ReachMargins(reach=rb, at_times=at, per_interval=per,
                        at_T=at_T, sound=bool(rb.sound_everywhere))


def reach_guarantee(margins, cbar, x1_0, target_margin, obstacle_margins,
                    obstacles=False):
    """The sentence `Plan.guarantee` gives for ``margin="reach"`` (an
    extension beyond the paper): which bound, from which initial state, and
    whether it is sound everywhere or relies on covered windows.

    Parameters
    ----------
    margins : ReachMargins
    cbar : float
        The disturbance bound.
    x1_0 : array_like
        The initial concrete state the reach bound starts from.
    target_margin : float
        The margin the target was shrunk by.
    obstacle_margins : array_like
        The margins the obstacles were grown by.
    obstacles : bool
        The task has obstacles.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.hierarchy.reach import (ReachBound, ReachMargins,
    ...                                       reach_guarantee)
    >>> rb = ReachBound(np.array([0.0, 1.0]), np.ones(2), np.ones(1),
    ...                 np.ones(2), np.ones(2, bool), [], {}, np.eye(2), 1.0,
    ...                 None, {})
    >>> m = ReachMargins(rb, np.ones(2), np.ones(1), 0.5, True)
    >>> "reach bound" in reach_guarantee(m, 0.1, [0, 0], 0.6, [])
    True
    """
    rb = margins.reach
    x = np.asarray(x1_0, dtype=float).reshape(-1)
    where = ("sound everywhere, exact along the nominal pairs"
             if not rb.windows else
             f"sound everywhere, exact along the nominal pairs outside "
             f"{len(rb.windows)} window(s) covered by "
             + ", ".join(sorted({str(w.cover) for w in rb.windows})))
    om = np.asarray(obstacle_margins, dtype=float).reshape(-1)
    obs = (f" and stays {float(om.min()):.4g} to {float(om.max()):.4g} away "
           "from every obstacle" if obstacles and om.size else "")
    avoid = (" and y_1(t) avoids the obstacles for all t in [0, T]"
             if obstacles else "")
    return (f"For every disturbance with ||c(t)|| <= cbar = {cbar:.4g} and "
            f"the initial concrete state x1_0 = "
            f"{np.array2string(x, precision=4, separator=', ')}, y_1(T) is "
            f"in the target{avoid}: the abstraction reaches the target "
            f"shrunk by {target_margin:.4g}{obs}, and the reach bound ("
            f"{where}) keeps ||y_1 - y_2|| within those margins (at most "
            f"{margins.at_T:.4g} at T).")
