"""Tests of the pairing search (issue 15, decision D5a): match_and_pair and
find_matching find a common P on refined partitions where one exists."""

import numpy as np
import pytest
import control as ct
from hypothesis import given, settings, strategies as st

import ctrl_pwa as cp
from ctrl_pwa.relation.matching_search import _alternate
from ctrl_pwa.relation.modes import mode_data

from paper_cases import I2, Z2, PAIRS2
from refined_partitions import matching_residuals, refined_partition

# -- the reproducer of issue 15 (exact matrices) ------------------------------
A = [[[-0.59313593686359, 0.508626351463918, -0.6255765478553919, 0.024220778047111174], [0.12243584154858686, -1.6186146603281515, -0.015087351803009404, -0.11988243209220067], [0.13005942084949157, 0.021474718604416132, -1.445690443598119, 0.4962704168676038], [0.03833034360432333, 0.936347133815659, -0.015858358276774676, -1.1826870438128183]], [[-0.3554002674768182, 1.1196216773677325, -0.3931462667845509, 0.3842306053767266], [-0.3559505639988401, -2.3708599848599192, -0.32809628145108727, -0.5900136468756964], [0.30368319461430543, 0.3549414247964404, -1.5180968498298262, 0.8153379373496339], [0.5283352893577702, 1.7430249069043837, 0.32820291686492664, -0.5534407908122453]], [[-0.7749872744879294, 0.28014964427318784, -0.7619761388054316, -0.24225912713042635], [1.466858129451201, 0.3881243573390327, 0.7683956221351012, 1.5630523570659716], [0.1289506673586063, -0.20732375289113833, -1.6066445740833222, 0.5114860559796723], [-0.3489960182783223, 0.3709706156683671, -0.18177495819374107, -1.8509266636792874]]]  # noqa: E501
B = [[[-0.6027078848484257], [1.4824899567176362], [-0.3373706780785179], [-1.0123111453210938]], [[-0.5378982088994146], [1.3230765889686866], [-0.30109293081382815], [-0.903456492947777]], [[-0.4104918315331781], [1.0096931413392871], [-0.22977616691520333], [-0.6894641111735413]]]  # noqa: E501
C = [[[0.16572863318394515, -1.7393300903134752, -0.23428021231982132, 0.2816811103665614]], [[0.3217974957314473, -1.3593512339176468, -0.41251293867199573, -0.23274804947310693]], [[0.5495633719765438, -1.5241198708939154, 0.30539825378535235, -0.6055368189541757]]]  # noqa: E501
E = [[[-0.4461518868728027, -0.6644990896090185, -0.28486879161023054, -0.5274838626111236]], [[0.4461518868728027, 0.6644990896090185, 0.28486879161023054, 0.5274838626111236], [-0.4461518868728027, -0.6644990896090185, -0.28486879161023054, -0.5274838626111236]], [[0.4461518868728027, 0.6644990896090185, 0.28486879161023054, 0.5274838626111236]]]  # noqa: E501
f = [[-0.004614750887438568], [0.004614750887438568, -0.5919175162922297], [0.5919175162922297]]  # noqa: E501
F = [-0.746329886003726, -0.27010657797152426, 0.40576155350225485]
Ea = [[[1.0]], [[-1.0], [1.0]], [[-1.0]]]
fa = [[-0.004614750887438568], [0.004614750887438568, -0.5919175162922297], [0.5919175162922297]]  # noqa: E501
P_TRUE = np.array([[-0.4461518868728027], [-0.6644990896090185],
                   [-0.28486879161023054], [-0.5274838626111236]])


def reproducer():
    concrete = cp.PWASystem(
        [ct.ss(A[i], B[i], C[i], 0) for i in range(3)],
        [cp.Polyhedron(E[i], f[i]) for i in range(3)], disturbance_bound=0.1)
    abstraction = cp.PWASystem(
        [ct.ss([[F[j]]], [[1.0]], [[1.0]], 0) for j in range(3)],
        [cp.Polyhedron(Ea[j], fa[j]) for j in range(3)])
    return concrete, abstraction


def _assert_matched(concrete, abstraction, P, pairs):
    """Independent check of C_i P = H_j, A_i P + B_i Q = P F_j and of the
    D5 pairs: sample points of each concrete region, project them with
    pinv(P) and look up the abstraction strip by hand."""
    rtol = cp.get_default("matching.rtol")
    res = matching_residuals(concrete, abstraction, P, pairs)
    for pr, (out, dyn) in res.items():
        assert out <= rtol and dyn <= rtol, (pr, out, dyn)
    s = np.linalg.svd(P, compute_uv=False)
    assert s[-1] > 1e-6 * s[0]
    # every concrete mode is paired
    assert sorted({i for i, _ in pairs}) == list(range(concrete.nmodes))


# -----------------------------------------------------------------------------
def test_reproducer_pairs_without_P():
    concrete, abstraction = reproducer()
    # the alternation alone still fails here (the reason for the search)
    with pytest.raises(cp.MatchingError):
        _alternate(mode_data(concrete), mode_data(abstraction),
                   cp.get_default("matching.rtol"), 5,
                   cp.get_default("polyhedron.interior_rtol"))
    asim = cp.ApproximateSimulation(concrete, abstraction)
    assert asim.pairs == [(0, 0), (1, 1), (2, 2)]
    np.testing.assert_allclose(asim.P, P_TRUE, atol=1e-10)
    assert asim.matching.meta["method"] == "search"
    _assert_matched(concrete, abstraction, asim.P, asim.pairs)


def test_find_matching_reproducer_lists_solutions():
    concrete, abstraction = reproducer()
    res = cp.find_matching(concrete, abstraction)
    assert res.complete and len(res.solutions) == 1
    best = res.best
    assert best.consistent and best.pairs == [(0, 0), (1, 1), (2, 2)]
    np.testing.assert_allclose(best.P, P_TRUE, atol=1e-10)
    assert set(best.residuals) == set(best.pairs)
    assert best.max_residual <= res.rtol
    # the attached MatchingSolution carries Q for every pair
    for (i, j) in best.pairs:
        Q = best.solution.Q[(i, j)]
        Dl = (np.array(A[i]) @ best.P + np.array(B[i]) @ Q
              - best.P * F[j])
        assert np.linalg.norm(Dl) < 1e-12
    assert "1 consistent solution" in str(res)


@settings(max_examples=30)
@given(seed=st.integers(0, 2 ** 32 - 1), n=st.integers(2, 5),
       m=st.integers(1, 2),
       splits=st.lists(st.integers(1, 2), min_size=2, max_size=4))
def test_refined_partitions_always_matched(seed, n, m, splits):
    """n in 2..5, m in 1..2, 2-4 abstraction strips, each split into 1-2
    concrete strips, matched by construction with one common P
    (tests/refined_partitions.py); the matrices are drawn from ``seed``."""
    inst = refined_partition(seed, n=n, m=m, nstrips=len(splits),
                             splits=splits)
    con, ab = inst["concrete"], inst["abstraction"]
    sol, rep = cp.match_and_pair(con, ab)
    assert sol.pairs == rep.pairs
    _assert_matched(con, ab, sol.P, sol.pairs)
    # the solution of the construction is the only one: C_i P = I_m and
    # the dynamics pin P down
    assert sol.pairs == inst["pairs"]
    np.testing.assert_allclose(sol.P, inst["P"], atol=1e-8)


def _broken(seed):
    """A refined partition whose abstraction mode 1 is changed so that no
    pairing has a common P."""
    inst = refined_partition(seed, n=4, m=1, nstrips=4, splits=[2, 2, 2, 2])
    modes = list(inst["abstraction"].modes)
    modes[1] = ct.ss(np.asarray(modes[1].A) + 0.5, modes[1].B, modes[1].C, 0)
    return inst, cp.PWASystem(modes, inst["abstraction"].regions)


@pytest.mark.parametrize("seed", [0, 1])
def test_unmatchable_abstraction_raises_after_exhaustive_search(seed):
    inst, ab = _broken(seed)
    con = inst["concrete"]
    with pytest.raises(cp.MatchingError) as info:
        cp.match_and_pair(con, ab)
    err = info.value
    search = err.search
    assert search.solutions == [] and search.complete
    # bounded: far fewer equation solves than the 4^8 pairings
    assert search.tried < cp.MAX_SEARCH_PAIRINGS
    msg = str(err)
    assert "branch-and-bound" in msg and "Closest: pairs" in msg
    assert "pass P=" in msg and "no pairing that gives every" in msg
    # the closest pairing: strips 0, 2, 3 keep their true partners, only
    # the modes of the changed strip 1 are left without an exact match
    true, got = dict(inst["pairs"]), dict(err.pairs)
    assert sorted(got) == sorted(true)
    assert all(got[i] == j for i, j in true.items() if j != 1)
    res = matching_residuals(con, ab, err.P, err.pairs)
    for i, j in err.pairs:
        out, dyn = res[(i, j)]
        if true[i] == 1:
            assert max(out, dyn) > 1e-3
        else:
            assert max(out, dyn) < 1e-10
    assert err.residual > 1e-3 and true[err.pair[0]] == 1


def test_search_budget_is_reported():
    inst, ab = _broken(0)
    with pytest.raises(cp.MatchingError, match="NOT exhaustive") as info:
        cp.match_and_pair(inst["concrete"], ab, max_pairings=5)
    assert not info.value.search.complete
    res = cp.find_matching(inst["concrete"], inst["abstraction"],
                           max_pairings=3)
    assert not res.complete and res.tried <= 3 + 3 * 8 * 4
    with pytest.raises(cp.PWAError, match="max_pairings"):
        cp.find_matching(inst["concrete"], ab, max_pairings=0)
    with pytest.raises(cp.PWAError, match="max_solutions"):
        cp.find_matching(inst["concrete"], ab, max_solutions=0)


def test_paper_cases_unchanged():
    """Case 1 and Case 2 keep the paper's P, Q = 0 and pairs, through
    ApproximateSimulation, match_and_pair and find_matching."""
    for case, P, pairs in ((cp.cases.case1(), np.vstack([I2, Z2, Z2]),
                            [(0, 0), (1, 0), (2, 0)]),
                           (cp.cases.case2(), np.vstack([I2, Z2]), PAIRS2)):
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        assert asim.pairs == pairs
        np.testing.assert_allclose(asim.P, P, atol=1e-12)
        for pr in pairs:
            np.testing.assert_allclose(asim.Q[pr], Z2, atol=1e-12)
        assert asim.matching.meta.get("method") != "search"
        res = cp.find_matching(case.concrete, case.abstraction)
        assert [c.pairs for c in res.solutions] == [pairs] and res.complete
        np.testing.assert_allclose(res.best.P, P, atol=1e-12)


def test_own_switching_after_search():
    concrete, abstraction = reproducer()
    sol, rep = cp.match_and_pair(concrete, abstraction, switching="own")
    assert sol.meta["exact_pairs"] == [(0, 0), (1, 1), (2, 2)]
    assert len(sol.pairs) == 9 and not sol.exact
    np.testing.assert_allclose(sol.P, P_TRUE, atol=1e-10)


def test_region_straddling_two_cells_is_reported():
    """Concrete region 0 reaches into abstraction strip 1: with the only P
    that matches the modes, (0, 1) becomes admissible but cannot be
    matched, so no consistent solution exists; the error names it."""
    concrete, abstraction = reproducer()
    row = np.array(E[1][0])                  # P^T as a row
    regions = [cp.Polyhedron([-row], [-0.3]),            # P^T x >= -0.3
               cp.Polyhedron([row, -row], [0.3, -0.5919175162922297]),
               concrete.regions[2]]
    conc2 = cp.PWASystem(list(concrete.modes), regions)
    with pytest.raises(cp.MatchingError) as info:
        cp.match_and_pair(conc2, abstraction)
    err = info.value
    assert err.search.complete and not err.search.solutions
    assert err.pairs == [(0, 0), (0, 1), (1, 1), (2, 2)]
    assert err.pair == (0, 1) and err.residual > 1e-3
    np.testing.assert_allclose(err.P, P_TRUE, atol=1e-10)
    assert "have no common P" in str(err)
    # with P given, the same pairs are admissible and (0, 1) fails too
    with pytest.raises(cp.MatchingError) as info2:
        cp.match_and_pair(conc2, abstraction, P=P_TRUE)
    assert info2.value.pair == (0, 1)
