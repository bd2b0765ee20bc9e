"""Redundant rows of polyhedra (ctrl_pwa.geometry.redundancy) and their
removal from the S-procedure of constraint generation (issue 23): the
reduced polyhedron is the same set (sampled membership, and every
removed row implied by a Farkas certificate found by an LP of its own,
checked here in numpy), the rows kept are the facets (vertex enumeration
in 2-D), and the certificates with and without the removal agree; the
paper cases are unchanged bit for bit."""

import itertools

import numpy as np
import pytest
from scipy.optimize import linprog

import ctrl_pwa as cp
from ctrl_pwa.certification.constraint_generation import \
    certify_constraint_generation
from ctrl_pwa.certification.constraint_generation.packing import cell_rows
from ctrl_pwa.errors import PWATypeError
from ctrl_pwa.geometry.redundancy import (irredundant, irredundant_rows,
                                          redundant_rows)
from checks import certify_objective as objective
from family_modes import arrangement_regions, family_instance


def implied_by_dual(E, f, k):
    """Row k of {E x >= f} implied by the others, decided by the Farkas
    LP max f_o'y s.t. E_o'y = E_k, y >= 0 (the dual of the redundancy LP,
    solved on its own) and checked in numpy: the residual and the bound.
    Returns the slack sum y_o f_o - f_k (>= 0: implied), or None."""
    o = np.delete(np.arange(E.shape[0]), k)
    res = linprog(-f[o], A_eq=E[o].T, b_eq=E[k], bounds=(0, None),
                  method="highs")
    if res.status != 0:
        return None
    y = np.maximum(res.x, 0.0)
    if np.linalg.norm(E[k] - y @ E[o]) > 1e-8 * (1 + y.sum()):
        return None
    return float(y @ f[o] - f[k])


def sample_box(n, count, rng, half=5.0):
    return rng.uniform(-half, half, size=(count, n))


def random_with_implied(rng, n, extra):
    """A box [-1, 1]^n plus ``extra`` rows implied with a margin (random
    normals, right-hand sides 0.2 below their minimum over the box) and
    the first box row repeated (implied, but only weakly)."""
    E = np.vstack([np.eye(n), -np.eye(n)])
    f = -np.ones(2 * n)
    R = rng.normal(size=(extra, n))
    g = -np.abs(R).sum(axis=1) - 0.2        # min of R_k x over the box
    E = np.vstack([E, R, E[:1]])
    f = np.concatenate([f, g, f[:1]])
    perm = rng.permutation(len(f))
    return cp.Polyhedron(E[perm], f[perm]), perm


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_implied_rows_found_and_weak_duplicates_kept(seed):
    rng = np.random.default_rng(seed)
    n = 3
    X, perm = random_with_implied(rng, n, extra=5)
    mask = redundant_rows([X])[0]
    where = np.argsort(perm)                  # original row -> position
    box = where[:2 * n]
    implied = where[2 * n:2 * n + 5]
    dup = where[-1]
    # the box rows stay, the implied ones go; the repeated row and its
    # twin only imply each other (optimum equal to f_k): both stay
    assert not mask[box].any()
    assert mask[implied].all()
    assert not mask[dup]
    assert mask.sum() == 5


@pytest.mark.parametrize("seed", [0, 1])
def test_arrangement_cells_reduced_are_the_same_sets(seed):
    rng = np.random.default_rng(100 + seed)
    n = 5
    regs = arrangement_regions(30, n, rng)
    masks = redundant_rows(regs)
    assert sum(m.sum() for m in masks) > 0   # arrangements repeat rows
    pts = sample_box(n, 4000, np.random.default_rng(seed))
    for X, mask in zip(regs, masks):
        E, f = np.asarray(X.E), np.asarray(X.f)
        R = irredundant(X)
        assert R.nconstraints == int((~mask).sum())
        # every removed row is implied (an LP of its own, numpy-checked)
        for k in np.flatnonzero(mask):
            slack = implied_by_dual(E, f, k)
            assert slack is not None and slack >= 0
        # every row kept is needed: dropping it alone enlarges the set
        for k in np.flatnonzero(~mask):
            slack = implied_by_dual(E, f, k)
            assert slack is None or slack < 1e-9
        # the same set on samples: boxes of half-width 5 and 2 r around
        # the cell's Chebyshev centre (r its radius)
        c, r = X.chebyshev_center()
        P = np.vstack([c + pts, c + (0.4 * min(r, 1.0)) * pts])
        inside_X = np.all(P @ E.T >= f, axis=1)
        inside_R = np.all(P @ R.E.T >= R.f, axis=1)
        assert np.array_equal(inside_X, inside_R)
        assert inside_X.any() and not inside_X.all()


def test_facets_of_a_polygon_by_vertex_enumeration():
    # 2-D: a row is a facet iff two vertices of the polygon lie on it
    rng = np.random.default_rng(7)
    ang = np.sort(rng.uniform(0, 2 * np.pi, 9))
    E = -np.column_stack([np.cos(ang), np.sin(ang)])
    f = -rng.uniform(1.0, 1.6, 9)            # E x >= f: u.x <= r
    X = cp.Polyhedron(E, f)
    V = X.vertices()
    on = np.abs(V @ E.T - f) <= 1e-9
    facets = np.flatnonzero(on.sum(axis=0) >= 2)
    assert irredundant_rows(X).tolist() == facets.tolist()
    assert len(facets) < 9                    # some rows are implied


def test_cached_per_polyhedron_and_typed_errors():
    X = cp.Polyhedron([[1.0], [1.0], [-1.0]], [0.0, -2.0, -1.0])
    a = irredundant_rows(X)
    assert irredundant_rows(X) is a
    assert a.tolist() == [0, 2]
    # no rows, one row, zero rows: nothing to decide, every row kept
    assert irredundant_rows(cp.Polyhedron.universe(2)).tolist() == []
    Z = cp.Polyhedron([[0.0, 0.0], [1.0, 0.0]], [-1.0, 0.0])
    assert irredundant_rows(Z).tolist() == [0, 1]
    with pytest.raises(PWATypeError, match="entry 0"):
        redundant_rows([np.eye(2)])


def _bound_pair(nm, n, seed, cond):
    con, absys, _ = family_instance("arrangement", nm, n, seed, cond)
    asim = cp.ApproximateSimulation(con, absys)
    joints = [asim.joint(*p) for p in asim.pairs]
    out = {}
    for reduce in (False, True):
        cp.set_defaults("constraint_generation", reduce_rows=reduce)
        try:
            cert, info = certify_constraint_generation(joints, 0.1,
                                                       return_info=True)
        finally:
            cp.reset_defaults()
        out[reduce] = (cert, info)
    return joints, out


def test_arrangement_certificate_with_fewer_rows_costs_little():
    joints, out = _bound_pair(24, 5, 3, 30.0)
    full, _ = out[False]
    red, info = out[True]
    assert red.prove().ok and full.prove().ok
    keep = cell_rows({J.pair: J for J in joints})
    dropped = 0
    for J in joints:
        b = J.Ebar.shape[0]
        gone = np.setdiff1d(np.arange(b), keep[J.pair])
        W = red.W[J.pair]
        g = J.Ebar[:, -1]
        kg = g[keep[J.pair]]
        if len(gone) and np.any(kg > 0) and np.any(kg < 0):
            # applied: the multipliers of the implied rows are zero ...
            assert np.all(W[gone] == 0) and np.all(W[:, gone] == 0)
            dropped += len(gone)
            # ... and those rows are implied by the others (the cell in
            # omega: Ebar[:, :N] omega >= -Ebar[:, -1])
            E, f = J.Ebar[:, :-1], -J.Ebar[:, -1]
            for k in gone:
                slack = implied_by_dual(E, f, k)
                assert slack is not None and slack >= 0
    assert dropped > 0
    # the reduced problem is the full one with the implied rows'
    # multipliers held at zero: a restriction, so its optimum is never
    # below the full one's (up to the loop's tolerance, CG_OBJECTIVE_RTOL
    # = 1e-5 of its master's optimum)
    assert objective(red) >= objective(full) * (1 - 1e-5)
    # what it costs is the products of the implied rows in the
    # S-procedure (tightness, never soundness).  On the arrangement
    # generator of stop 29 it was 2e-9; on this instance of the exact-cell
    # generator (stop 30) it is 8.6e-4 in the objective and 2.8e-4 in the
    # bound (objective 1.20535 against 1.20431; the Clarabel master on the
    # same rows gives the same two numbers, so it is the rows, not
    # block_sdp).  The test holds that cost to 1e-3: a reduction that
    # dropped rows the S-procedure needs would cost more
    assert objective(red) <= objective(full) * (1 + 1e-3)
    assert full.bound * (1 - 1e-5) <= red.bound <= full.bound * (1 + 1e-3)


@pytest.mark.parametrize("which", ["case1", "case2"])
def test_paper_cases_unchanged_bit_for_bit(which):
    case = getattr(cp.cases, which)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    joints = [asim.joint(*p) for p in asim.pairs]
    # constraint generation (certify's default path since stop 30) on
    # the paper cases: the same numbers with and without the reduction (Case 1 is a cone; Case 2's implied rows are those of
    # cells whose kept rows would have one sign, which keep every row)
    certs = {}
    for reduce in (False, True):
        cp.set_defaults("constraint_generation", reduce_rows=reduce)
        try:
            certs[reduce] = (
                cp.certify(joints, lam=1.0),
                cp.certify(joints, lam=1.0, method="constraint_generation"))
        finally:
            cp.reset_defaults()
    for a, b in zip(certs[False], certs[True]):
        assert a.bound == b.bound
        for p in a.pairs:
            assert np.array_equal(a.M[p], b.M[p])
            assert np.array_equal(a.W[p], b.W[p])
