"""Which concrete cells the certified tube around a planned run can meet
(an extension beyond the paper, issue 21; docs page "Planning with a
guarantee", section "Only the cells the tube meets").

On an interval where the simulation function is at most B, the joint
state omega = (x~, x_2) lies in {omega' M omega <= B^2 - m} (S^2 =
omega' M omega + m, Mbar = blkdiag(M, m)).  Along a plan x_2(t) is known,
so x~ lies in the slice of that ellipsoid at x_2, and the concrete state
x_1 = P x_2 + x~ in

    { x_1 : (x_1 - z)' M11 (x_1 - z) <= B^2 - m - x_2' Sigma x_2 },
    z = (P - M11^-1 M12) x_2,   Sigma = M22 - M21 M11^-1 M12 (>= 0),

the tube at that time.  Cell i = {E x >= f} (unit rows) can contain a
point of it only if every row r satisfies

    E_r z + sqrt(E_r M11^-1 E_r') sqrt(B^2 - m - x_2' Sigma x_2) >= f_r

(the support function of the ellipsoid); a cell that one row excludes
cannot be active.  Between the sub-grid points x_2 moves by at most rho
(the motion bound of the trajectory bound), which enters as
||(P - M11^-1 M12)' E_r'|| rho in the first term and by lowering
||Sigma^½ x_2|| by ||Sigma^½|| rho in the second.  The test is per row, so
it may keep a cell the tube misses but never drops one it meets.
"""

import numpy as np

from ...geometry.rows import unit_rows

__all__ = []

#: Restrict the pairs of the trajectory bound to the cells the tube meets
#: (the default).  False gives the rule before issue 21 (every pair of the
#: planned abstraction mode); only `benchmarks/bench_plan_cells.py` sets
#: it, as its baseline.
RESTRICT = True

#: Relative reserve of the row test against rounding: a row excludes a
#: cell only by more than this fraction of its terms (not a tolerance of
#: the guarantee; it only keeps more cells).
_RESERVE = 1e-9


class TubeCells:
    """Per pair p = (i, j): the data of the row test of cell i against the
    tube (module docs); built once per task by `tube_cells`.

    ``lin[p]``: (G_r, ||G_r||) with G_r = (P - M11^-1 M12)' E_r' per row;
    ``f[p]``, ``s[p]`` (sqrt(E_r M11^-1 E_r')), ``Sh[p]`` (Sigma^½) and its
    norm, ``m[p]`` (the lifting constant, 0 on unlifted pairs).  A pair
    whose M11 is not positive definite has no entry (it stays a candidate
    everywhere)."""

    def __init__(self, asim, cert):
        n = asim.concrete.nstates
        P = np.asarray(asim.P, dtype=float)
        regions = [unit_rows(R.E, R.f) for R in asim.concrete.regions]
        self.data = {}
        for p in cert.pairs:
            M = np.asarray(cert.M[p], dtype=float)
            M = 0.5 * (M + M.T)
            M11, M12, M22 = M[:n, :n], M[:n, n:], M[n:, n:]
            w, V = np.linalg.eigh(M11)
            if not (w.size and w.min() > 0 and np.all(np.isfinite(w))):
                continue
            Minv = (V / w) @ V.T
            E, f = regions[p[0]]
            if E.shape[0] == 0:
                continue                      # the whole space: always met
            G = (P - Minv @ M12).T @ E.T      # (m, rows)
            s = np.sqrt(np.maximum(np.einsum("ri,ij,rj->r", E, Minv, E),
                                   0.0))
            Sig = M22 - M12.T @ Minv @ M12
            ws, Vs = np.linalg.eigh(0.5 * (Sig + Sig.T))
            Sh = (Vs * np.sqrt(np.maximum(ws, 0.0))) @ Vs.T
            lift = float(cert.m[p]) if cert.lifted[p] else 0.0
            self.data[p] = (G, np.linalg.norm(G, axis=0), f, s, Sh,
                            float(np.linalg.norm(Sh, 2)), lift)

    def thresholds(self, keys, xf, rho):
        """(len(keys), M) array: the smallest bound B on S at which the
        tube on the sub-interval starting at sub-grid point i (x_2 =
        ``xf[:, i]``, motion at most ``rho[i]``) can meet the pair's cell;
        0 where the cell holds the centre, +0 for pairs without data.
        Pair p is a candidate under S <= B iff B >= thresholds[p, i]."""
        Mpts = xf.shape[1]
        out = np.zeros((len(keys), Mpts))
        for r, key in enumerate(keys):
            if key not in self.data:
                continue
            G, gn, f, s, Sh, shn, lift = self.data[key]
            mot = gn[:, None] * rho[None, :]
            lin = G.T @ xf + mot                             # (rows, M)
            gap = f[:, None] - lin
            # the reserve covers the rounding of every term (no cancellation)
            gap = gap - _RESERVE * (np.abs(f)[:, None] + np.abs(G).T
                                    @ np.abs(xf) + mot)
            # a row with s = 0 (degenerate) excludes nothing
            need = np.where(s[:, None] > 0,
                            gap / np.where(s > 0, s, 1.0)[:, None],
                            -np.inf)
            need = need.max(axis=0)                          # (M,)
            q = np.maximum(np.linalg.norm(Sh @ xf, axis=0) - shn * rho, 0.0)
            th = np.sqrt(lift + q ** 2 + np.maximum(need, 0.0) ** 2)
            out[r] = np.where(need > 0, th * (1.0 - _RESERVE), 0.0)
        return out


def tube_cells(asim, cert):
    """The `TubeCells` of a task, or None when there is nothing to restrict
    (one concrete cell) or `RESTRICT` is off."""
    if not RESTRICT:
        return None
    regions = getattr(asim.concrete, "regions", None)
    if not regions or len(regions) <= 1:
        return None
    tc = TubeCells(asim, cert)
    return tc if tc.data else None
