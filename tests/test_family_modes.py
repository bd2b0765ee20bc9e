"""The hyperplane-arrangement layout of the benchmark family
(tests/family_modes.py, issue 23 item 2): the cell enumeration against an
LP over every sign vector, and the regions of every seed at 200x12 (the
regions bench_scale --family certifies) checked from their rows alone:
each holds a ball of at least the stated radius (an LP in R^n whose
centre is checked in numpy), any two are separated by a hyperplane whose
two sides they take (disjoint interiors), no point near a cell's centre
lies in the interior of two cells, and the cells taken are connected by
shared facets."""

import itertools
from math import comb

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import linprog

from family_modes import (ARRANGEMENT_MIN_RADIUS, arrangement_cells,
                          arrangement_regions, family_instance)


def cell_by_lp(a, b, s, box):
    """The largest ball radius of {s_i (a_i z - b_i) >= 0} in the box
    |z| <= box, one LP (capped at 1: only its sign matters here)."""
    k, dim = a.shape
    sg = np.where(s, 1.0, -1.0)
    res = linprog(np.r_[np.zeros(dim), -1.0],
                  A_ub=np.hstack([-sg[:, None] * a,
                                  np.linalg.norm(a, axis=1)[:, None]]),
                  b_ub=-sg * b, bounds=[(-box, box)] * dim + [(None, 1.0)],
                  method="highs")
    return -res.fun if res.status == 0 else -np.inf


@pytest.mark.parametrize("seed", [0, 1])
def test_arrangement_cells_are_every_sign_vector_with_an_interior(seed):
    rng = np.random.default_rng(seed)
    k, dim = 7, 3
    a = rng.normal(size=(k, dim))
    b = rng.uniform(-1.0, 1.0, size=k)
    cells = arrangement_cells(a, b)
    # a box holding every vertex (every cell has one) meets every cell
    box = 1.0 + 2.0 * max(
        np.abs(np.linalg.solve(a[list(t)], b[list(t)])).max()
        for t in itertools.combinations(range(k), dim))
    # independently: every one of the 2^k sign vectors whose cell has an
    # interior point in the box (an LP each)
    truth = {np.array(s, bool).tobytes()
             for s in itertools.product((False, True), repeat=k)
             if cell_by_lp(a, b, np.array(s, bool), box) > 1e-9}
    got = {s.tobytes() for s in cells}
    assert len(got) == len(cells)                 # no repeats
    assert got == truth
    assert len(truth) == sum(comb(k, i) for i in range(dim + 1))


def signs_over_hyperplanes(regions):
    """(regions, H) matrix in {-1, 0, 1}: the side of each distinct
    hyperplane (rows normalised, matched up to sign) a region's rows
    take, from the Polyhedron rows only."""
    rows = []
    for X in regions:
        E, f = np.asarray(X.E, float), np.asarray(X.f, float)
        nrm = np.linalg.norm(E, axis=1)
        rows.append(np.column_stack([E / nrm[:, None], f / nrm]))
    allr = np.vstack(rows)
    # orient each row so that its first entry of size is positive
    lead = np.argmax(np.abs(allr[:, :-1]) > 1e-6, axis=1)
    sgn = np.sign(allr[np.arange(len(allr)), lead])
    key = np.round(allr * sgn[:, None], 9)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    S = np.zeros((len(regions), len(uniq)))
    at = 0
    for p, r in enumerate(rows):
        S[p, inv[at:at + len(r)]] = sgn[at:at + len(r)]
        at += len(r)
    return S


def chebyshev_in_Rn(regions, n, cap=1.0, box=1e4):
    """Centre and radius of the largest ball (capped) in each region, in
    R^n: one block-diagonal LP over the regions' own rows E x >= f, the
    centres checked in numpy (the radius returned is the one the centre
    achieves, not the LP's value)."""
    vals, rows, cols, rhs, at = [], [], [], [], 0
    for j, X in enumerate(regions):
        E, f = np.asarray(X.E, float), np.asarray(X.f, float)
        nrm = np.linalg.norm(E, axis=1)
        blk = np.hstack([-E, nrm[:, None]])
        r, c = np.indices(blk.shape)
        vals.append(blk.ravel())
        rows.append((at + r).ravel())
        cols.append((j * (n + 1) + c).ravel())
        rhs.append(-f)
        at += len(f)
    A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                              np.concatenate(cols))),
                      shape=(at, len(regions) * (n + 1)))
    res = linprog(np.tile(np.r_[np.zeros(n), -1.0], len(regions)),
                  A_ub=A, b_ub=np.concatenate(rhs),
                  bounds=([(-box, box)] * n + [(None, cap)]) * len(regions),
                  method="highs")
    assert res.status == 0
    C = res.x.reshape(len(regions), n + 1)[:, :n]
    r = np.array([np.min((np.asarray(X.E) @ c - np.asarray(X.f))
                         / np.linalg.norm(X.E, axis=1))
                  for X, c in zip(regions, C)])
    return C, r


def test_arrangement_regions_build_for_every_seed_at_200x12():
    n, nmodes = 12, 200
    for seed in range(20):
        info = {}
        # the rng family_instance hands the layout
        regs = arrangement_regions(nmodes, n,
                                   np.random.default_rng(10_000 + seed),
                                   info=info)
        assert len(regs) == nmodes
        assert info["cells"] == sum(comb(info["k"], i) for i in range(4))
        # non-empty, no sliver: a ball of the stated radius, its centre
        # checked against every row in numpy
        C, r = chebyshev_in_Rn(regs, n)
        assert np.all(r >= ARRANGEMENT_MIN_RADIUS * (1 - 1e-6)), seed
        S = signs_over_hyperplanes(regs)
        # interiors pairwise disjoint: for every pair a hyperplane with
        # one region on each side
        pos, neg = (S > 0).astype(float), (S < 0).astype(float)
        apart = pos @ neg.T + neg @ pos.T
        np.fill_diagonal(apart, 1)
        assert np.all(apart >= 1), seed
        # the same on points: each centre, and points within 0.9 r of
        # it, lie in the interior of their own region and no other
        rng = np.random.default_rng(seed)
        u = rng.normal(size=(nmodes, 4, n))
        u *= (0.9 * r[:, None, None] * rng.uniform(size=(nmodes, 4, 1))
              / np.linalg.norm(u, axis=2, keepdims=True))
        pts = np.vstack([C, (C[:, None, :] + u).reshape(-1, n)])
        owner = np.r_[np.arange(nmodes), np.repeat(np.arange(nmodes), 4)]
        inside = np.column_stack([
            np.all(pts @ np.asarray(X.E).T - np.asarray(X.f) > 0, axis=1)
            for X in regs])
        assert np.array_equal(inside.sum(axis=1), np.ones(len(pts))), seed
        assert np.all(inside[np.arange(len(pts)), owner]), seed
        # connected by shared facets (sign vectors one flip apart)
        diff = (S[:, None, :] != S[None, :, :]).sum(axis=2)
        adj = diff == 1
        seen, todo = {0}, [0]
        while todo:
            p = todo.pop()
            for q in np.flatnonzero(adj[p]):
                if q not in seen:
                    seen.add(int(q))
                    todo.append(int(q))
        assert len(seen) == nmodes, seed


def test_family_instance_uses_the_arrangement_regions():
    con, _, _ = family_instance("arrangement", 30, 5, seed=4)
    regs = arrangement_regions(30, 5, np.random.default_rng(10_004))
    for X, Y in zip(con.regions, regs):
        assert np.array_equal(np.asarray(X.E), np.asarray(Y.E))
        assert np.array_equal(np.asarray(X.f), np.asarray(Y.f))
