"""Candidate filtering, facet adjacency, overlaps, admissible pairs and
mode(x) against brute force over all pairs of regions (written here
independently: one LP per pair, a loop over every region).

Random partitions: strips along a random direction, grids of boxes
(axis-aligned and rotated), fans of cones, cells of random hyperplane
arrangements, and random (overlapping) boxes.
"""

import numpy as np
import control as ct
from hypothesis import given, settings, strategies as st
from scipy.linalg import null_space
from scipy.optimize import linprog

import ctrl_pwa as cp

#: The interior tolerance of the library (relative to max(1, ||centre||)).
TOL = cp.tolerances.INTERIOR_RTOL
#: Membership tolerance of Polyhedron.contains, restated for the
#: brute-force mode.
CTOL = cp.tolerances.CONTAINS_RTOL


# -- brute force -----------------------------------------------------------
def bf_cheb(E, f):
    """max r s.t. E x - ||E_k|| r >= f, r <= 1; (centre, r) or (None, -inf)."""
    E = np.asarray(E, float)
    n = E.shape[1]
    if len(f) == 0:
        return np.zeros(n), np.inf
    if n == 0:
        return (np.zeros(0), np.inf) if np.all(f <= CTOL) else (None, -np.inf)
    nr = np.linalg.norm(E, axis=1)
    c = np.r_[np.zeros(n), -1.0]
    res = linprog(c, A_ub=np.c_[-E, nr], b_ub=-np.asarray(f, float),
                  bounds=[(None, None)] * n + [(None, 1.0)], method="highs")
    if res.status != 0:
        return None, -np.inf
    return res.x[:n], res.x[-1]


def bf_overlaps(regs):
    out = []
    for i in range(len(regs)):
        for j in range(i + 1, len(regs)):
            E = np.vstack([regs[i].E, regs[j].E])
            f = np.r_[regs[i].f, regs[j].f]
            c, r = bf_cheb(E, f)
            if c is not None and r > TOL * max(1.0, np.linalg.norm(c)):
                out.append((i, j))
    return out


def bf_facets(regs):
    """(i, j) whose intersection contains an (n-1)-ball inside the
    hyperplane of some row of region i."""
    out = []
    for i in range(len(regs)):
        for j in range(i + 1, len(regs)):
            E = np.vstack([regs[i].E, regs[j].E])
            f = np.r_[regs[i].f, regs[j].f]
            hit = False
            for a, b in zip(regs[i].E, regs[i].f):
                x0 = a * b / (a @ a)
                Z = null_space(a[None, :])
                G = E @ Z
                h = f - E @ x0
                flat = np.linalg.norm(G, axis=1) <= 1e-9
                if np.any(h[flat] > 1e-9 * np.maximum(1, np.abs(f[flat]))):
                    continue
                y, r = bf_cheb(G[~flat], h[~flat])
                if y is None:
                    continue
                x = x0 + Z @ y
                if r > TOL * max(1.0, np.linalg.norm(x)):
                    hit = True
                    break
            if hit:
                out.append((i, j))
    return out


def bf_modes_of(regs, x):
    out = []
    for k, R in enumerate(regs):
        ok = True
        for a, b in zip(R.E, R.f):
            s = a @ x - b
            scale = max(1.0, abs(b), np.linalg.norm(a) * np.linalg.norm(x))
            if s < -CTOL * scale:
                ok = False
        if ok:
            out.append(k)
    return out


# -- random partitions -----------------------------------------------------
def rotation(rng, n):
    return np.linalg.qr(rng.normal(size=(n, n)))[0]


def strips(rng, n, k, br=None):
    a = rng.normal(size=n)
    if br is None:
        br = np.sort(rng.choice(np.arange(-30, 30), size=k,
                                replace=False)) / 10
    regs = []
    for s in range(k + 1):
        E, f = [], []
        if s > 0:
            E.append(a), f.append(br[s - 1] * np.linalg.norm(a))
        if s < k:
            E.append(-a), f.append(-br[s] * np.linalg.norm(a))
        regs.append(cp.Polyhedron(np.array(E), np.array(f), dim=n))
    return regs


def grid(rng, n, sizes, rotate):
    Rm = rotation(rng, n) if rotate else np.eye(n)
    cuts = [np.sort(rng.choice(np.arange(-20, 20), size=g - 1,
                               replace=False)) / 10 for g in sizes]
    regs = []
    for idx in np.ndindex(*sizes):
        E, f = [], []
        for c, k in enumerate(idx):
            if k > 0:
                E.append(Rm[c]), f.append(cuts[c][k - 1])
            if k < sizes[c] - 1:
                E.append(-Rm[c]), f.append(-cuts[c][k])
        regs.append(cp.Polyhedron(np.array(E).reshape(-1, n), np.array(f),
                                  dim=n))
    return regs


def fan(rng, k, extra_dims):
    ang = np.sort(rng.uniform(0, 2 * np.pi, size=k))
    n = 2 + extra_dims
    regs = []
    for s in range(k):
        t0, t1 = ang[s], ang[(s + 1) % k] + (2 * np.pi if s == k - 1 else 0)
        if t1 - t0 >= np.pi - 1e-3 or t1 - t0 < 1e-2:
            return None                    # keep the cones pointed
        n0 = np.r_[-np.sin(t0), np.cos(t0), np.zeros(extra_dims)]
        n1 = np.r_[np.sin(t1), -np.cos(t1), np.zeros(extra_dims)]
        regs.append(cp.Polyhedron(np.array([n0, n1]), [0.0, 0.0], dim=n))
    return regs


def arrangement(rng, n, k):
    H = rng.integers(-3, 4, size=(k, n)).astype(float)
    H = H[np.linalg.norm(H, axis=1) > 0]
    if len(H) == 0:
        H = np.eye(n)[:1]
    b = rng.integers(-3, 4, size=len(H)).astype(float)
    regs = []
    for signs in np.ndindex(*([2] * len(H))):
        s = np.where(np.array(signs) == 0, 1.0, -1.0)
        R = cp.Polyhedron(H * s[:, None], b * s, dim=n)
        c, r = bf_cheb(R.E, R.f)
        if c is not None and r > 1e-6:
            regs.append(R)
    return regs


def random_boxes(rng, n, k):
    lo = rng.integers(-4, 4, size=(k, n)).astype(float)
    hi = lo + rng.integers(1, 4, size=(k, n))
    return [cp.Polyhedron.box(a, b) for a, b in zip(lo, hi)]


@st.composite
def partitions(draw):
    kind = draw(st.sampled_from(["strips", "grid", "rgrid", "fan",
                                 "arrangement", "boxes"]))
    rng = np.random.default_rng(draw(st.integers(0, 10 ** 6)))
    if kind == "strips":
        return kind, strips(rng, draw(st.integers(1, 3)),
                            draw(st.integers(1, 6)))
    if kind in ("grid", "rgrid"):
        n = draw(st.integers(2, 3))
        sizes = [draw(st.integers(1, 3)) for _ in range(n)]
        return kind, grid(rng, n, sizes, kind == "rgrid")
    if kind == "fan":
        return kind, fan(rng, draw(st.integers(3, 7)), draw(st.integers(0, 1)))
    if kind == "arrangement":
        return kind, arrangement(rng, draw(st.integers(2, 3)),
                                 draw(st.integers(1, 4)))
    return kind, random_boxes(rng, draw(st.integers(1, 3)),
                              draw(st.integers(2, 7)))


@settings(max_examples=20)
@given(partitions(), st.integers(0, 10 ** 6))
def test_adjacency_overlaps_and_locate_equal_brute_force(data, seed):
    kind, regs = data
    if not regs or len(regs) < 2:
        return
    adj = cp.region_adjacency(regs)
    assert [(i, j) for i, j, _ in adj.overlaps] == bf_overlaps(regs), kind
    for i, j, w in adj.overlaps:
        assert regs[i].contains(w) and regs[j].contains(w)
    if kind == "boxes":
        return                  # overlapping: no partition to walk on
    assert adj.facets == bf_facets(regs), kind
    for i, j in adj.facets:
        assert (i, j) in adj.contacts
        assert j in adj.neighbors(i) and i in adj.neighbors(j)
    # points: random ones, and points on the shared facets
    rng = np.random.default_rng(seed)
    n = regs[0].dim
    pts = list(rng.uniform(-4, 4, size=(6, n)))
    for R in regs[:4]:
        c, _ = bf_cheb(R.E, R.f)
        pts.append(c)
        pts.append(c + 1e-3 * rng.normal(size=n))
    for x in pts:
        inside = bf_modes_of(regs, x)
        assert adj.contains_all(x).nonzero()[0].tolist() == inside
        assert adj.locate(x) == (inside[0] if inside else None)
        for h in (0, len(regs) - 1):
            got = adj.locate(x, hint=h)
            assert (got in inside) if inside else got is None


def unit_mode(n):
    return ct.ss(-np.eye(n), np.ones((n, 1)), np.eye(1, n), 0)


@settings(max_examples=12)
@given(partitions(), st.integers(0, 10 ** 6))
def test_pwasystem_mode_overlap_check_equal_brute_force(data, seed):
    kind, regs = data
    if not regs:
        return
    n = regs[0].dim
    modes = [unit_mode(n)] * len(regs)
    ov = bf_overlaps(regs)
    if ov:
        try:
            cp.PWASystem(modes, regs)
        except cp.RegionError as err:
            i, j = ov[0]
            assert f"regions {i} and {j} overlap" in str(err)
        else:
            raise AssertionError("overlap not detected")
        return
    sys = cp.PWASystem(modes, regs)
    assert sys.check().ok
    rng = np.random.default_rng(seed)
    for x in rng.uniform(-4, 4, size=(8, n)):
        inside = bf_modes_of(regs, x)
        assert sys.modes_of(x) == inside
        if inside:
            assert sys.mode(x) == inside[0]
            assert sys.mode(x, hint=inside[-1]) == inside[-1]
        else:
            try:
                sys.mode(x)
            except cp.OutsideDomainError:
                pass
            else:
                raise AssertionError("point outside every region")
    facets = bf_facets(regs)
    for i in range(len(regs)):
        assert sys.neighbors(i) == sorted(
            {b for a, b in facets if a == i} | {a for a, b in facets if b == i})


def bf_pairs(con_regs, abs_regs, P):
    """Admissible pairs and reasons, one LP per pair (D4, D5)."""
    Pp = np.linalg.pinv(P)
    adm, pruned = [], []
    for i, R in enumerate(con_regs):
        for j, X in enumerate(abs_regs):
            E = np.vstack([R.E, X.E @ Pp])
            f = np.r_[R.f, X.f]
            c, r = bf_cheb(E, f)
            if c is None or (r < 0 and not cp.Polyhedron(E, f).contains(c)):
                pruned.append(((i, j), "cell is empty"))
            elif r > TOL * max(1.0, np.linalg.norm(c)):
                adm.append((i, j))
            else:
                pruned.append(((i, j), "lower"))
    return adm, pruned


@settings(max_examples=12)
@given(st.integers(0, 10 ** 6), st.sampled_from(["strips", "grid", "fan"]))
def test_admissible_pairs_equal_brute_force(seed, kind):
    rng = np.random.default_rng(seed)
    n, m = 3, 2
    if kind == "strips":
        con_regs = strips(rng, n, 4)
        abs_regs = strips(rng, m, 3)
    elif kind == "grid":
        con_regs = grid(rng, n, [2, 2, 2], False)
        abs_regs = grid(rng, m, [2, 3], True)
    else:
        con_regs = fan(rng, 5, 1)
        abs_regs = fan(rng, 4, 0)
        if con_regs is None or abs_regs is None:
            return
    P = rng.normal(size=(n, m))
    con = cp.PWASystem([unit_mode(n)] * len(con_regs), con_regs)
    absys = cp.PWASystem([ct.ss(-np.eye(m), np.ones((m, 1)), np.eye(1, m),
                                0)] * len(abs_regs), abs_regs)
    rep = cp.admissible_pairs(con, absys, P)
    adm, pruned = bf_pairs(con_regs, abs_regs, P)
    assert rep.pairs == adm
    got = [(p, "lower" if w.startswith("cell is lower") else w)
           for p, w in rep.pruned]
    assert got == pruned and len(rep.pruned) == len(pruned)
    assert len(rep.cells) == len(con_regs) * len(abs_regs)
    # "own" switching: both factors have interior, so every pair
    own = cp.admissible_pairs(con, absys, P, switching="own")
    assert own.pairs == [(i, j) for i in range(len(con_regs))
                         for j in range(len(abs_regs))]
    assert own.pruned == []


def test_large_strip_partition_needs_no_overlap_lp():
    """1000 strips: no pair is a candidate for an overlap (no LP), and the
    999 facets are found with one LP each."""
    regs = strips(np.random.default_rng(0), 4, 999,
                  br=np.linspace(-50.0, 50.0, 999))
    adj = cp.region_adjacency(regs)
    assert adj.overlaps == []
    assert adj.facets == [(k, k + 1) for k in range(999)]
    assert adj.nlp == 999
    assert adj.neighbors(500) == [499, 501]
