"""The switching logic of the hybrid engine, in numpy only.

Nothing here integrates: this module answers the geometric questions of a
switched run on the stacked rows ``E z >= f`` of all regions
(`Partition`), and decides how a run continues at a point
(`decide`).  Each decision is one of four small named types:

* `Move` -- continue in a mode (its field enters its region);
* `Slide` -- slide on the facet ``facet`` (a row index) between modes
  ``a`` and ``b`` with Filippov's convex combination;
* `Stuck` -- no field points in and no sliding on one facet exists; the
  least outward mode is given as a best effort;
* `Outside` -- the state lies in no region (or only in the one being left,
  whose field points out).

The rules are those of the simulation-semantics section of
docs/decisions.md: the next mode is chosen by the vector field (the
largest minimum entry rate through the active rows, never the index
order), a tangential contact is decided by a probe (higher-order
information, supplied by the caller), and sliding is recognised on one
facet at a time.  `one_sided` gives the one-sided limits under which a
state-dependent signal is evaluated for a mode.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..config import get_default

__all__ = ["one_sided"]

#: Rounding noise of a row slack E_k z - f_k, in units of eps times
#: |f_k| + ||E_k|| ||z||.
NOISE_EPS = 64.0

EPS = float(np.finfo(float).eps)
TINY = float(np.finfo(float).tiny)

#: `Partition.first_dip` runs in Python floats when the rows times samples
#: of a segment are at most this many (beyond, numpy is cheaper).
_DIP_SCALAR_SIZE = 64


def vnorm(x):
    """``np.linalg.norm(x)`` of a real float vector: the same operations
    (``x.ravel().dot(x.ravel())``, then the square root) without numpy's
    dispatch, which costs more than the arithmetic for the short vectors
    of a switching decision (internal to the engine).

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa.simulation.switching import vnorm
    >>> x = np.array([3.0, 4.0, 1e-9])
    >>> bool(vnorm(x) == np.linalg.norm(x))
    True
    """
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


# ---------------------------------------------------------------------------
# decisions
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Move:
    """Continue in mode ``mode``."""

    mode: int


@dataclass(frozen=True)
class Slide:
    """Slide on the facet (row index ``facet`` of the stacked rows, a row
    of region ``a``) between modes ``a`` and ``b``."""

    a: int
    b: int
    facet: int


@dataclass(frozen=True)
class Stuck:
    """No mode can continue; ``mode`` is the least outward one (best
    effort)."""

    mode: int


@dataclass(frozen=True)
class Outside:
    """The state leaves the domain."""


class _Membership(tuple):
    """The (slack, scale, inside) triple of `Partition.membership` on a
    subset, carrying the candidate modes and the subset rows' values
    (`Partition.candidates`) for `decide`."""

    def __new__(cls, triple, cands, vals):
        self = super().__new__(cls, triple)
        self.cands, self.vals = cands, vals
        return self


# ---------------------------------------------------------------------------
# the stacked rows of a partition
# ---------------------------------------------------------------------------
class Partition:
    """The rows ``E z >= f`` of all regions stacked (``owner[r]`` is the
    region of row r), with the tolerances of one run.

    Parameters
    ----------
    regions : list of Polyhedron
        One region per mode, all in R^nz.
    nz : int
        Dimension of the state.
    contains_rtol, gap_rtol, direction_rtol, parallel_rtol : float
        ``polyhedron.contains_rtol``, ``polyhedron.interior_rtol``,
        ``hybrid.direction_rtol`` and ``hybrid.parallel_rtol`` of
        `ctrl_pwa.defaults`, read once per run.
    """

    def __init__(self, regions, nz, contains_rtol, gap_rtol, direction_rtol,
                 parallel_rtol):
        self.nq = len(regions)
        self.nz = nz
        self.contains_rtol = contains_rtol
        self.gap_rtol = gap_rtol
        self.direction_rtol = direction_rtol
        self.parallel_rtol = parallel_rtol
        Es = [r.E for r in regions]
        fs = [r.f for r in regions]
        self.counts = np.array([E.shape[0] for E in Es], dtype=int)
        self.starts = np.concatenate([[0], np.cumsum(self.counts)])
        self.E = np.vstack(Es) if Es else np.zeros((0, nz))
        self.f = np.concatenate(fs) if fs else np.zeros(0)
        self.nrows = self.f.size
        self.owner = np.repeat(np.arange(self.nq), self.counts)
        self.rn = np.linalg.norm(self.E, axis=1)
        self.rn_safe = np.where(self.rn > 0, self.rn, 1.0)
        self.absf = np.maximum(1.0, np.abs(self.f))
        self.rows_of = [np.arange(self.starts[q], self.starts[q + 1])
                        for q in range(self.nq)]
        self._blocks = {}
        # f, row norm, |f| scale and safe row norm of every row, so that
        # the rows of a subset or region are taken with one copy
        self._side = np.column_stack([self.f, self.rn, self.absf,
                                      self.rn_safe])
        self.rn_safe_list = self.rn_safe.tolist()

    def subset(self, modes):
        """A candidate set for `membership`: (modes, their rows, and the
        data of those rows: E, f, row norms, |f| scales, None, the modes
        as a list, each mode's positions among the rows, the rows as a
        list)."""
        ml = sorted(set(int(q) for q in modes))
        rows = (np.concatenate([self.rows_of[q] for q in ml])
                if ml else np.zeros(0, dtype=int))
        spans, p = {}, 0            # mode -> its positions in the subset
        for q in ml:
            spans[q] = (p, p + self.rows_of[q].size)
            p = spans[q][1]
        side = self._side[rows]          # f, rn, |f| scale of the rows
        return (np.array(ml, dtype=int), rows, self.E[rows], side[:, 0],
                side[:, 1], side[:, 2], None, tuple(ml), spans,
                tuple(rows.tolist()))

    def candidates(self, z, bridge, subset):
        """`membership` on a subset, for `decide`: (slack, tol scale, the
        modes of the subset whose regions contain z (ascending), and the
        subset rows' slack and scale as Python floats).  The same
        arithmetic as `membership`; the per-region test runs in Python
        over the few rows of the subset instead of numpy passes over all
        regions."""
        _, rows, Er, fr, rn, absf, _, ml, spans, _ = subset
        zn = vnorm(z)
        s = np.empty(self.nrows)
        scale = np.empty(self.nrows)
        sr = Er @ z - fr
        scr = self.contains_rtol * np.maximum(absf, rn * zn)
        s[rows], scale[rows] = sr, scr
        lim = scr
        if bridge:
            lim = np.maximum(scr, self.gap_rtol * max(1.0, zn) * rn)
        srl, scl, liml = sr.tolist(), scr.tolist(), lim.tolist()
        cands = []
        for q in ml:
            p0, p1 = spans[q]
            if not any(srl[i] < -liml[i] for i in range(p0, p1)):
                cands.append(q)
        return s, scale, cands, (srl, scl)

    def subset_entry_rate(self, q, fq, subset, vals):
        """`entry_rate` of mode q of a subset from the row values of
        `candidates` (the same active rows, products and minimum)."""
        tol = self.direction_rtol * vnorm(fq)
        p0, p1 = subset[8][q]
        if p1 == p0:
            return math.inf, tol
        srl, scl = vals
        rl = subset[9]
        act = [rl[i] for i in range(p0, p1) if abs(srl[i]) <= scl[i]]
        if not act:
            return math.inf, tol
        rsafe = self.rn_safe_list
        r = [a / rsafe[k] for a, k in zip((self.E[act] @ fq).tolist(), act)]
        if any(v != v for v in r):
            return math.nan, tol          # numpy's min propagates NaN
        return min(r), tol

    def block(self, rows):
        """(E, f, row norms, safe row norms, |f| scales) of the rows
        ``rows`` (an index array the caller keeps, e.g. ``rows_of[q]``),
        taken once per array: the fancy-indexed copies a segment's row
        tests would otherwise take at every call."""
        hit = self._blocks.get(id(rows))
        if hit is not None and hit[0] is rows:
            return hit[1]
        side = self._side[rows]
        blk = (self.E[rows], side[:, 0], side[:, 1], side[:, 3],
               side[:, 2])
        self._blocks[id(rows)] = (rows, blk)
        return blk

    def membership(self, z, bridge=False, subset=None):
        """(slack, tol scale, per-region containment)

        ``scale`` is the containment tolerance of `Polyhedron.contains`
        (``polyhedron.contains_rtol``), and rows within it of their
        boundary are the active rows.  With ``bridge`` a region also
        contains z when no row is violated by more than the gap tolerance
        of `PWASystem.check` (``polyhedron.interior_rtol * max(1, ||z||)``,
        its Chebyshev-radius test): a gap that check does not report is
        bridged, so that check and simulate apply one tolerance policy.

        With ``subset`` (from `subset`) only the regions of the subset are
        tested (the others are reported as not containing z) and only
        their rows of ``slack`` and ``scale`` are filled: the cost does not
        grow with the number of regions."""
        zn = vnorm(z)
        if subset is None:
            s = self.E @ z - self.f
            scale = self.contains_rtol * np.maximum(self.absf, self.rn * zn)
            lim = scale
            if bridge:
                lim = np.maximum(scale,
                                 self.gap_rtol * max(1.0, zn) * self.rn)
            bad = s < -lim
            nbad = np.bincount(self.owner[bad], minlength=self.nq)
            return s, scale, nbad == 0
        s, scale, cands, vals = self.candidates(z, bridge, subset)
        inside = np.zeros(self.nq, dtype=bool)
        inside[cands] = True
        return _Membership((s, scale, inside), cands, vals)

    def active_rows(self, q, s, scale):
        """Rows of region q within the containment tolerance of their
        boundary."""
        rows = self.rows_of[q]
        return rows[np.abs(s[rows]) <= scale[rows]]

    def entry_rate(self, q, fq, s, scale):
        """(min entry rate of the field fq over the active rows of region
        q, direction tolerance); inf without active rows."""
        tol = self.direction_rtol * vnorm(fq)
        if self.rows_of[q].size == 0:
            return math.inf, tol
        act = self.active_rows(q, s, scale)
        if act.size == 0:
            return math.inf, tol
        r = (self.E[act] @ fq) / self.rn_safe[act]
        return float(r.min()), tol

    def closest_region(self, z):
        """(q, (violation, local row)) of the region whose worst normalised
        row slack at z is the largest (the first such region)."""
        g = (self.E @ z - self.f) / self.rn_safe
        worst = np.zeros(self.nq)
        nonempty = self.counts > 0
        if np.any(nonempty):
            worst[nonempty] = np.minimum.reduceat(
                g, self.starts[:-1][nonempty])
        q = int(np.argmax(worst))
        rows = self.rows_of[q]
        if rows.size == 0:
            return q, (0.0, -1)
        j = int(np.argmin(g[rows]))
        return q, (float(g[rows][j]), j)

    def slide_exit_rows(self, a, b, k):
        """Rows of regions a and b that end a slide on facet k: all but
        the facet itself (and rows on the same hyperplane)."""
        nn = self.E[k] / self.rn_safe[k]
        c = self.f[k] / self.rn_safe[k]
        rows = []
        for r in np.concatenate([self.rows_of[a], self.rows_of[b]]):
            r = int(r)
            if r == k:
                continue
            er = self.E[r] / self.rn_safe[r]
            fr = self.f[r] / self.rn_safe[r]
            cos = float(er @ nn)
            ptol = self.parallel_rtol
            if (abs(abs(cos) - 1.0) < ptol
                    and abs(fr - cos * c) <= ptol * max(1.0, abs(c))):
                continue     # the same hyperplane as the facet
            rows.append(r)
        return np.array(rows, dtype=int)

    def on_event(self, g, rows, z):
        """Whether the event values g of the rows ``rows`` put z on an
        event surface (within the containment tolerance)."""
        if not len(rows):
            return False
        scale = self.contains_rtol * np.maximum(
            self.absf[rows], self.rn[rows] * np.linalg.norm(z))
        return bool(np.any(np.asarray(g) <= scale))

    def slide_exit(self, n, va, vb, g, rows, z):
        """Which exit of a sliding segment on the facet with normal n
        fired at z, given the fields va, vb of its two modes and the
        values g of its row events: ('a'|'b'|'row', row)."""
        nn = float(np.linalg.norm(n))
        vs = max(float(np.linalg.norm(va)), float(np.linalg.norm(vb)), TINY)
        cand = [(abs(float(n @ va)) / (nn * vs), "a", -1),
                (abs(float(n @ vb)) / (nn * vs), "b", -1)]
        if len(rows):
            sc = np.maximum(self.absf[rows], self.rn[rows] * np.linalg.norm(z))
            for r, gv, sv in zip(rows, g, sc):
                cand.append((abs(float(gv)) / float(sv), "row", int(r)))
        best = min(cand, key=lambda c: c[0])
        return best[1], best[2]

    def _first_dip_scalar(self, absf, rn, G, D, h, zn):
        """`first_dip` element by element in Python floats, for the few
        rows and samples of a short segment (several times cheaper than
        the numpy expressions there, and the same IEEE operations in the
        same order, so the same answer; ``h``: the step lengths, a list).
        Returns (True, k or None), or
        (None, None) when a value is not finite (numpy decides)."""
        Gl, Dl, hs, zl = G.tolist(), D.tolist(), h, zn.tolist()
        if not math.isfinite(sum(map(sum, Gl)) + sum(map(sum, Dl))
                             + sum(hs) + sum(zl)):
            return None, None
        crt = self.contains_rtol
        absf, rn = absf.tolist(), rn.tolist()
        lin_eps = NOISE_EPS * EPS
        for k, hk in enumerate(hs):
            for gr, dr, af, rr in zip(Gl, Dl, absf, rn):
                g0, g1 = gr[k], gr[k + 1]
                d0, d1 = dr[k] * hk, dr[k + 1] * hk
                tol = crt * max(af, rr * zl[k])
                dg = g1 - g0
                low = min(g0, g1) - 0.25 * max(abs(d0 - dg), abs(d1 - dg))
                if not (low < -tol and g0 >= -tol):
                    continue
                a = 2.0 * (g0 - g1) + d0 + d1
                b = 3.0 * (g1 - g0) - 2.0 * d0 - d1
                c = d0
                pmin = min(g0, g1)
                if abs(a) <= lin_eps * (abs(b) + abs(c) + TINY):
                    roots = ((-c) / (2.0 * b),) if b != 0.0 else ()
                else:
                    sq = math.sqrt(max(b * b - 3.0 * a * c, 0.0))
                    roots = ((-b + sq) / (3.0 * a), (-b - sq) / (3.0 * a))
                for r in roots:
                    if 0.0 < r < 1.0:
                        pmin = min(pmin, ((a * r + b) * r + c) * r + g0)
                if pmin < -tol:
                    return True, k
        return True, None

    def project(self, z, k):
        """Project z onto the hyperplane of row k."""
        return project(z, self.E[k], self.f[k])

    def first_dip(self, rows, ts, zs, F, start):
        """First sample interval k >= start on which a row of ``rows`` may
        go below zero although no event was reported (a crossing and
        return inside one integrator step, or a sample already outside).
        Uses the cubic Hermite interpolant of g = E z - f with g' = E F
        (``F[:, j]``: the field at sample ``start + j``).  Returns k or
        None."""
        N = ts.size
        idx = np.arange(start, N)
        Er, fr, rnr, _, absfr = self.block(rows)
        G = Er @ zs[:, idx] - fr[:, None]
        D = Er @ F
        Z = zs[:, idx[:-1]]
        zn = np.sqrt(np.add.reduce(Z * Z, axis=0))     # np.linalg.norm's
        #                                                 operations, axis 0
        if G.size <= _DIP_SCALAR_SIZE:
            tl = ts[start:].tolist()
            hs = [b - a for a, b in zip(tl, tl[1:])]      # np.diff
            found, k = self._first_dip_scalar(absfr, rnr, G, D, hs, zn)
            if found is not None:
                return None if k is None else start + k
        h = np.diff(ts[idx])
        g0, g1 = G[:, :-1], G[:, 1:]
        d0, d1 = D[:, :-1] * h, D[:, 1:] * h
        tol = self.contains_rtol * np.maximum(absfr[:, None],
                                              rnr[:, None] * zn)
        # quick bound: the Hermite cubic differs from the chord by at most
        # max(|d0 - dg|, |d1 - dg|) / 4 (dg = g1 - g0)
        dg = g1 - g0
        low = np.minimum(g0, g1) - 0.25 * np.maximum(np.abs(d0 - dg),
                                                     np.abs(d1 - dg))
        cand = (low < -tol) & (g0 >= -tol)
        if not np.any(cand):
            return None
        a = 2.0 * (g0 - g1) + d0 + d1
        b = 3.0 * (g1 - g0) - 2.0 * d0 - d1
        c = d0
        pmin = np.minimum(g0, g1)
        with np.errstate(divide="ignore", invalid="ignore"):
            disc = np.maximum(b * b - 3.0 * a * c, 0.0)
            sq = np.sqrt(disc)
            lin = np.abs(a) <= NOISE_EPS * EPS * (np.abs(b) + np.abs(c)
                                                  + TINY)
            roots = [np.where(lin, -c / (2.0 * b), (-b + sq) / (3.0 * a)),
                     np.where(lin, np.nan, (-b - sq) / (3.0 * a))]
            for s in roots:
                ok = (s > 0.0) & (s < 1.0)
                ps = ((a * s + b) * s + c) * s + g0
                pmin = np.where(ok & cand, np.minimum(pmin, ps), pmin)
        bad = np.any((pmin < -tol) & cand, axis=0)
        hits = np.flatnonzero(bad)
        return int(idx[hits[0]]) if hits.size else None


def project(z, e, c):
    """Project z onto the hyperplane e . z = c."""
    ee = float(e @ e)
    if ee == 0.0:
        return z
    return z - e * ((float(e @ z) - c) / ee)


# ---------------------------------------------------------------------------
# the decision
# ---------------------------------------------------------------------------
def decide(part, t, z, field, probe, prefer=None, subset=None):
    """How the run continues at (t, z): a `Move`, `Slide`, `Stuck` or
    `Outside`.

    ``field(q, t, z)`` evaluates the field of mode q; ``probe(q, t, z, s,
    scale)`` decides a tangential contact (+1 the trajectory stays in
    region q, -1 it leaves, 0 undecided).  ``prefer`` is the mode being
    left (kept on ties).  With ``subset`` (`Partition.subset`) only those
    regions are considered.  Where the state would leave every region, a
    gap narrower than the tolerance of `PWASystem.check` is bridged (see
    `Partition.membership`)."""
    d = _decide(part, t, z, field, probe, prefer, False, subset)
    if isinstance(d, Outside):
        d = _decide(part, t, z, field, probe, prefer, True, subset)
    return d


def _decide(part, t, z, field, probe, prefer, bridge, subset):
    m = part.membership(z, bridge, subset)
    s, scale, inside = m
    if subset is None:
        cands = [int(q) for q in np.flatnonzero(inside)]
    else:               # the same tests, on the subset's rows only
        cands, vals = m.cands, m.vals
    if not cands:
        return Outside()
    info = {}
    valid = []
    for q in cands:
        fq = field(q, t, z)
        if subset is None:
            r, tol = part.entry_rate(q, fq, s, scale)
        else:
            r, tol = part.subset_entry_rate(q, fq, subset, vals)
        info[q] = (r, fq, tol)
        if r >= -tol:
            valid.append((r, q, tol))
    if valid:
        return _entering(part, t, z, probe, prefer, valid, s, scale)
    slide = _sliding(part, prefer, cands, info, s, scale)
    if slide is not None:
        return slide
    if cands == [prefer]:
        # only the region being left contains the point and its field
        # points out: the trajectory leaves the domain
        return Outside()
    # stuck: best effort, the least outward field
    return Stuck(max(cands, key=lambda q: (info[q][0], q != prefer, -q)))


def _entering(part, t, z, probe, prefer, valid, s, scale):
    """Among the modes whose field does not leave their region (``valid``:
    (rate, mode, tol)), the one to continue with: the largest minimum
    entry rate, the mode being left on ties; a tangential contact is
    decided by the probe."""
    rmax = max(v[0] for v in valid)
    order = sorted(valid, key=lambda v: (
        not (v[1] == prefer and v[0] >= rmax - v[2]), -v[0], v[1]))
    fallback = None
    for r, q, tol in order:
        if r > tol:
            return Move(q)      # enters through every active row
        # tangent to an active row: the side is decided by higher-order
        # information (a short probe integration)
        side = probe(q, t, z, s, scale)
        if side > 0:
            return Move(q)
        if side == 0 and fallback is None:
            fallback = q
    if fallback is not None:
        return Move(fallback)
    return Move(order[0][1])


def _sliding(part, prefer, cands, info, s, scale):
    """No field points into its region: a sliding motion on one facet, or
    None.  Mode a leaves through exactly one active row k, a neighbour b
    points back across it, and the Filippov field leaves neither region
    through another active row."""
    order = ([prefer] if prefer in info else []) + \
        [q for q in cands if q != prefer]
    for a in order:
        ra, fa, tola = info[a]
        act = part.active_rows(a, s, scale)
        if act.size == 0:
            continue
        rates = (part.E[act] @ fa) / part.rn_safe[act]
        out = act[rates < -tola]
        if out.size != 1:
            continue             # leaves through a corner: no sliding
        k = int(out[0])
        n = part.E[k] / part.rn_safe[k]
        sa = float(n @ fa)
        partners = []
        for b in cands:
            if b == a:
                continue
            rb, fb, tolb = info[b]
            sb = float(n @ fb)
            if sb <= tolb:
                continue
            bact = part.active_rows(b, s, scale)
            score = 0.0
            if bact.size:
                cos = (part.E[bact] @ n) / part.rn_safe[bact]
                score = float(-cos.min())
            partners.append((-score, b, sb, fb))
        for _, b, sb, fb in sorted(partners, key=lambda p: p[:2]):
            if _filippov_stays(part, a, b, k, n, sa, sb, fa, fb, s, scale):
                return Slide(a, b, k)
    return None


def _filippov_stays(part, a, b, k, n, sa, sb, fa, fb, s, scale):
    """The Filippov field f_s = a f_a + (1 - a) f_b on facet k must not
    leave a or b through another active row (that would be sliding on a
    corner)."""
    al = sb / (sb - sa)
    fs = fb + al * (fa - fb)
    tols = part.direction_rtol * max(float(np.linalg.norm(fa)),
                                     float(np.linalg.norm(fb)))
    for r in np.concatenate([part.rows_of[a], part.rows_of[b]]):
        if r == k or abs(s[r]) > scale[r]:
            continue
        er = part.E[r] / part.rn_safe[r]
        if abs(abs(float(er @ n)) - 1.0) < part.parallel_rtol:
            continue     # the facet itself
        if float(er @ fs) < -tols:
            return False
    return True


# ---------------------------------------------------------------------------
# one-sided limits of state-dependent signals
# ---------------------------------------------------------------------------
def one_sided(region, *, rtol=None):
    """The map x -> x_q under which a state-dependent signal is evaluated
    for the mode of ``region`` (Filippov's one-sided limits).

    A state-dependent disturbance w(t, x) may jump on a facet of the
    partition (e.g. ``sign`` of a boundary distance).  Filippov's solution
    uses, for each mode, the field *as seen from inside its region*: its
    one-sided limit on the facet, and its continuation across it (where the
    integrator's stages overshoot the facet before the crossing is
    located).  So w is evaluated at ``x`` while ``x`` lies in the region by
    more than a tiny distance ``d = rtol * max(1, ||x||)``, and otherwise at
    ``x`` moved (minimum-norm correction) so that every row closer than
    ``d`` to its boundary has slack ``d``.  This is an extension beyond the
    paper (which assumes w(t) only); see the simulation-semantics section
    of docs/decisions.md.

    Parameters
    ----------
    region : Polyhedron
    rtol : float, optional
        Nudge distance relative to max(1, ||x||); default
        ``hybrid.facet_nudge_rtol``.

    Returns
    -------
    callable
        ``inside(x) -> ndarray``; returns ``x`` itself in the interior.

    Examples
    --------
    >>> import numpy as np
    >>> from ctrl_pwa import Polyhedron
    >>> from ctrl_pwa.simulation.switching import one_sided
    >>> inside = one_sided(Polyhedron([[1.0]], [0.5]))        # x >= 0.5
    >>> w = lambda x: -np.sign(x[0] - 0.5)
    >>> float(w(inside(np.array([0.5])))), float(w(inside(np.array([0.4]))))
    (-1.0, -1.0)
    >>> inside(np.array([2.0]))
    array([2.])
    """
    rtol = get_default("hybrid.facet_nudge_rtol", rtol)
    rn = np.linalg.norm(region.E, axis=1)
    keep = rn > 0
    E = region.E[keep] / rn[keep, None]
    f = region.f[keep] / rn[keep]
    if E.shape[0] == 0:
        return lambda x: x

    def inside(x):
        s = E @ x - f
        d = rtol * max(1.0, vnorm(x))
        act = s < d
        if not act.any():
            return x
        Ea = E[act]
        if Ea.shape[0] == 1:
            return x + Ea[0] * (d - s[act][0])
        corr = np.linalg.lstsq(Ea, d - s[act], rcond=None)[0]
        return x + corr
    return inside

