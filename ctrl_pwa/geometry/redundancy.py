"""Redundant rows of polyhedra {x : E x >= f}: which rows the others
imply, by an exact LP test, batched over many polyhedra (an extension
beyond the paper, used by the certification of many pairs; see
``docs/scale.md``).

Row k of {x : E x >= f} is *redundant* when the other rows imply it:
min { E_k x : E_o x >= f_o, o != k } >= f_k.  Removing a redundant row
does not change the set.  The test here is one LP per row (HiGHS, through
`scipy.optimize.linprog`), all rows of all polyhedra of a batch in one
block-diagonal LP (the blocks are independent, so its optimum is every
block's optimum), on the unit-normalised rows u_k = E_k / ||E_k||,
g_k = f_k / ||E_k||, with row k's own bound lowered by one unit
(u_k x >= g_k - 1) so that every LP is bounded and feasible whenever the
polyhedron is non-empty (HiGHS reports some unbounded LPs as infeasible).

A row is declared redundant only when it is so *with a margin*, and the
LP's answer is checked in numpy (never trusting a solver status):

* the LP's optimum is at least g_k + delta, with
  delta = ``defaults['polyhedron.redundancy_rtol'] * max(1, |g_k|)``
  (far above HiGHS's tolerances, 1e-7 absolute), and
* its dual gives a Farkas certificate: multipliers y >= 0 (clipped) on
  the other rows with ||u_k - sum_o y_o u_o|| <= 1e-9 (1 + sum_o y_o),
  and sum_o y_o g_o >= g_k + delta / 2, the bound's own multiplier zero.
  Then u_k x = sum_o y_o u_o x + r'x >= g_k + delta / 2 - ||r|| ||x|| on
  the other rows, so row k holds at every point of them within
  ||x|| <= delta / (2 ||r||).

Rows implied with a margin can be dropped all at once: on a segment from
a point of the set to a point that satisfies every row but some of the
dropped ones, the first dropped row to reach its bound would do so at a
point of its other rows, where it holds with the margin.

Every other row is kept ("keep when in doubt"): a row the other rows only
*weakly* imply (an LP optimum equal to g_k, e.g. one of two equal rows),
zero rows, and all rows of a polyhedron whose LP fails.  So the rows kept
describe the same set, up to rows that are implied (the set can only be
the same); and a certificate that uses fewer rows of a cell (an
S-procedure multiplier zero on the others) holds on a set that contains
the cell, so it is sound whatever rows are dropped.

Examples
--------
The square 0 <= x <= 1 with the implied row x_0 + x_1 >= -1:

>>> import numpy as np
>>> import ctrl_pwa as cp
>>> from ctrl_pwa.geometry.redundancy import irredundant, redundant_rows
>>> X = cp.Polyhedron([[1, 0], [0, 1], [-1, 0], [0, -1], [1, 1]],
...                   [0, 0, -1, -1, -1])
>>> redundant_rows([X])[0].tolist()
[False, False, False, False, True]
>>> irredundant(X).nconstraints
4
"""

import numpy as np
import scipy.sparse as sps
from scipy.optimize import linprog

from ..config import get_default
from ..errors import PWATypeError
from .polyhedron import Polyhedron

# reached by module path (ctrl_pwa.geometry.redundancy), not exported by
# the package face: the certification uses it on the cells of the pairs
__all__ = []

#: Most LP variables (rows times dimension) in one batched LP (a count:
#: HiGHS's time grows faster than the size; measured on 200 cells of a
#: hyperplane arrangement in R^12, 2,400 LPs: 2.5 s in batches of 150
#: variables, 1.2-1.5 s from 400 to 2,000, 6.7 s in one LP of 28,800).
_BATCH_VARS = 4_000

#: Relative residual of the Farkas certificate of a redundant row (a
#: ratio, relative to 1 + the sum of the multipliers).
_FARKAS_RTOL = 1e-9

#: Singular values of the unit rows below this fraction of the largest
#: are the cylinder directions of the LPs (a ratio; `_solve_batch`).
_RANK_RTOL = 1e-10


def _unit_rows(X):
    E = np.asarray(X.E, dtype=float)
    f = np.asarray(X.f, dtype=float)
    nrm = np.linalg.norm(E, axis=1)
    ok = nrm > 0
    U = np.zeros_like(E)
    g = np.zeros_like(f)
    U[ok] = E[ok] / nrm[ok, None]
    g[ok] = f[ok] / nrm[ok]
    return U, g, ok


def _solve_batch(items):
    """items: (index, U, g, ok) of polyhedra with >= 2 nonzero rows; per
    polyhedron, the list of (live rows, t, x, y) of its LPs, from one
    block-diagonal LP.  Each LP is posed in the row space of its
    polyhedron (x = V z, V orthonormal, from the SVD of the rows: the set
    is a cylinder along the rest), which changes nothing that matters:
    `_decide` checks the answer on the original rows."""
    cols, rows, vals, cost, rhs, blocks = [], [], [], [], [], []
    nv = nc = 0
    for idx, U, g, ok in items:
        live = np.flatnonzero(ok)
        Ul, gl = U[live], g[live]
        bl = len(live)
        _, sv, Vt = np.linalg.svd(Ul, full_matrices=False)
        V = Vt[sv > _RANK_RTOL * sv[0]].T              # (n, r)
        Z = Ul @ V
        n = Z.shape[1]
        r, c = np.nonzero(Z)
        for t in range(bl):
            # block t: min u_t x s.t. U_l x >= g_l, bound of t lowered by 1
            rows.append(nc + r)
            cols.append(nv + c)
            vals.append(-Z[r, c])
            shift = np.zeros(bl)
            shift[t] = 1.0
            rhs.append(-(gl - shift))
            cost.append(Z[t])
            blocks.append((idx, live, t, nv, nc, n, bl, V))
            nv += n
            nc += bl
    A = sps.csr_matrix((np.concatenate(vals),
                        (np.concatenate(rows), np.concatenate(cols))),
                       shape=(nc, nv))
    res = linprog(np.concatenate(cost), A_ub=A, b_ub=np.concatenate(rhs),
                  bounds=(None, None), method="highs")
    out = {}
    if res.status != 0 or res.x is None:
        return out                              # in doubt: keep every row
    z = res.x
    lam = -np.asarray(res.ineqlin.marginals, dtype=float)
    for idx, live, t, v0, c0, n, bl, V in blocks:
        out.setdefault(idx, []).append((live, t, V @ z[v0:v0 + n],
                                        lam[c0:c0 + bl]))
    return out


def redundant_rows(polys, *, rtol=None):
    """Which rows of each polyhedron the other rows imply, with a margin
    (an extension beyond the paper; the module docs give the test).

    Parameters
    ----------
    polys : sequence of Polyhedron
    rtol : float, optional
        The margin delta relative to max(1, |f_k| / ||E_k||); default
        ``defaults['polyhedron.redundancy_rtol']``, read at call time.

    Returns
    -------
    list of ndarray of bool
        One mask per polyhedron, True for a row that the other rows imply
        (proven by the LP and its Farkas certificate); False for every
        row in doubt.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.geometry.redundancy import redundant_rows
    >>> X = cp.Polyhedron([[1.0], [1.0], [-1.0]], [0.0, -2.0, -1.0])
    >>> redundant_rows([X])[0].tolist()        # x >= -2 follows from x >= 0
    [False, True, False]
    """
    rtol = get_default("polyhedron.redundancy_rtol", rtol)
    polys = list(polys)
    for k, X in enumerate(polys):
        if not isinstance(X, Polyhedron):
            raise PWATypeError(
                f"redundant_rows: entry {k} is a {type(X).__name__}, not a "
                "Polyhedron; build one with Polyhedron(E, f) (E x >= f).")
    masks = [np.zeros(X.nconstraints, dtype=bool) for X in polys]
    todo = []
    for k, X in enumerate(polys):
        U, g, ok = _unit_rows(X)
        if np.count_nonzero(ok) >= 2:
            todo.append((k, U, g, ok))
    batch, size = [], 0
    for item in todo + [None]:
        if item is not None:
            b, n = item[1].shape
            nl = int(np.count_nonzero(item[3]))
            cost = nl * min(n, nl)
        if batch and (item is None or size + cost > _BATCH_VARS):
            _decide(batch, masks, rtol)
            batch, size = [], 0
        if item is not None:
            batch.append(item)
            size += cost
    return masks


def _decide(batch, masks, rtol):
    """Solve one batch and set the masks of the rows proven redundant."""
    sols = _solve_batch(batch)
    for idx, U, g, ok in batch:
        for live, t, x, y in sols.get(idx, ()):
            k = live[t]
            delta = rtol * max(1.0, abs(g[k]))
            if not float(U[k] @ x) >= g[k] + delta:
                continue
            y = np.maximum(y, 0.0)
            if y[t] != 0.0:
                continue                  # the lowered bound is active
            Ul, gl = U[live], g[live]
            resid = np.linalg.norm(U[k] - y @ Ul)
            if resid > _FARKAS_RTOL * (1.0 + y.sum()):
                continue
            if float(y @ gl) >= g[k] + 0.5 * delta:
                masks[idx][k] = True


def irredundant_rows(X, *, rtol=None):
    """Indices of the rows of ``X`` that `redundant_rows` keeps (every row
    not proven implied by the others), in their order; cached on ``X``
    (a `Polyhedron` is immutable) per ``rtol``.  An extension beyond the
    paper.

    Parameters
    ----------
    X : Polyhedron
    rtol : float, optional
        As for `redundant_rows`.

    Returns
    -------
    ndarray of int

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.geometry.redundancy import irredundant_rows
    >>> X = cp.Polyhedron([[1.0], [1.0], [-1.0]], [0.0, -2.0, -1.0])
    >>> irredundant_rows(X).tolist()
    [0, 2]
    """
    return _irredundant_rows_many([X], rtol=rtol)[0]


def _irredundant_rows_many(polys, *, rtol=None):
    """`irredundant_rows` of many polyhedra, the LPs of those not cached
    yet batched (`redundant_rows`)."""
    rtol = get_default("polyhedron.redundancy_rtol", rtol)
    polys = list(polys)
    out = [None] * len(polys)
    need = []
    for k, X in enumerate(polys):
        if not isinstance(X, Polyhedron):
            raise PWATypeError(
                f"irredundant_rows: entry {k} is a {type(X).__name__}, not "
                "a Polyhedron; build one with Polyhedron(E, f) (E x >= f).")
        hit = X.__dict__.get("_irredundant_cache", {}).get(rtol)
        if hit is not None:
            out[k] = hit
        else:
            need.append(k)
    if need:
        masks = redundant_rows([polys[k] for k in need], rtol=rtol)
        for k, mask in zip(need, masks):
            keep = np.flatnonzero(~mask)
            keep.setflags(write=False)
            polys[k].__dict__.setdefault("_irredundant_cache", {})[rtol] = keep
            out[k] = keep
    return out


def irredundant(X, *, rtol=None):
    """The same set as ``X`` without the rows the others imply
    (`irredundant_rows`; ``X`` itself when every row is kept).  An
    extension beyond the paper.

    Examples
    --------
    >>> import ctrl_pwa as cp
    >>> from ctrl_pwa.geometry.redundancy import irredundant
    >>> X = cp.Polyhedron([[1.0], [1.0], [-1.0]], [0.0, -2.0, -1.0])
    >>> irredundant(X).E.ravel().tolist(), irredundant(X).f.tolist()
    ([1.0, -1.0], [0.0, -1.0])
    """
    keep = irredundant_rows(X, rtol=rtol)
    if len(keep) == X.nconstraints:
        return X
    return Polyhedron(X.E[keep], X.f[keep], dim=X.dim)
