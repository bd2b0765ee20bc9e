"""to_pandas(): columns and lengths of both responses and the reports."""

import warnings

import control as ct
import numpy as np
import pytest

import ctrl_pwa as cp

pd = pytest.importorskip("pandas")    # in the test extra, so it runs in CI


def two_modes():
    m0 = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]])
    m1 = ct.ss([[0.0]], [[2.0]], [[3.0]], [[0.0]])
    return cp.PWASystem([m0, m1], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])


def test_hybrid_response_table():
    # x' = u = 1 from x = -1: the switch at t = 1 is not a requested time
    r = two_modes().simulate(np.linspace(0.0, 2.0, 8), [-1.0], inputs=1.0)
    df = r.to_pandas()
    assert df.columns.tolist() == ["time", "u[0]", "y[0]", "x[0]", "mode",
                                   "sliding"]
    assert len(df) == r.time.size == 10      # 8 samples + the switch twice
    np.testing.assert_array_equal(df["time"], r.time)
    np.testing.assert_array_equal(df["x[0]"], r.states[0])
    # independent: the mode is the side of x = 0, the output C_i x
    x = r.states[0]
    t = r.time
    k = int(np.nonzero(np.diff(t) == 0)[0][0])   # the switch, sampled twice
    assert t[k] == pytest.approx(1.0, abs=1e-9) and abs(x[k]) < 1e-9
    expect = np.r_[np.zeros(k + 1, int), np.ones(t.size - k - 1, int)]
    np.testing.assert_array_equal(df["mode"], expect)
    np.testing.assert_allclose(df["y[0]"], np.where(expect == 0, x, 3 * x))
    assert not df["sliding"].any()


@pytest.fixture(scope="module")
def case1_response():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.0)
    resp = asim.simulate(np.linspace(0.0, 1.0, 21), case.x1_0, case.x2_0,
                         case.ubar, disturbance=case.disturbance)
    return case, asim, resp


def test_approx_response_table(case1_response):
    case, asim, resp = case1_response
    df = resp.to_pandas(kappa=case.kappa)
    n, m = asim.concrete.nstates, asim.P.shape[1]
    q, k = asim.abstraction.ninputs, asim.concrete.noutputs
    expect = (["time"] + [f"ubar[{i}]" for i in range(q)]
              + [f"y1[{i}]" for i in range(k)]
              + [f"y2[{i}]" for i in range(k)]
              + [f"x1[{i}]" for i in range(n)]
              + [f"x2[{i}]" for i in range(m)]
              + ["mode_i", "mode_j", "pair", "sliding", "error_norm", "S",
                 "bound_trajectory", "bound_corrected", "bound_paper",
                 "disturbance_norm"])
    assert df.columns.tolist() == expect
    assert len(df) == resp.time.size
    # error norm recomputed from the table's own outputs
    e = df[[f"y1[{i}]" for i in range(k)]].to_numpy() - \
        df[[f"y2[{i}]" for i in range(k)]].to_numpy()
    np.testing.assert_allclose(df["error_norm"], np.linalg.norm(e, axis=1),
                               rtol=1e-12)
    # the pair index points into resp.pairs and matches (mode_i, mode_j)
    for row in df[["mode_i", "mode_j", "pair"]].itertuples(index=False):
        assert resp.pairs[row.pair] == (row.mode_i, row.mode_j)
    # every bound holds on every row
    for kind in ("trajectory", "corrected", "paper"):
        assert (df["error_norm"] <= df[f"bound_{kind}"]).all()
    # the paper's kappa enters only the paper's column
    df1 = resp.to_pandas(kappa=1.0)
    assert (df1["bound_trajectory"] == df["bound_trajectory"]).all()
    assert not (df1["bound_paper"] == df["bound_paper"]).all()


def test_report_tables(case1_response):
    _, asim, _ = case1_response
    rep = asim.certificate.verify()
    df = rep.to_pandas()
    assert df.columns.tolist() == ["pair", "check", "value", "scale",
                                   "margin", "ok"]
    assert len(df) == len(rep.rows) and df["ok"].all()
    assert set(df["pair"]) - {None} == set(asim.pairs)   # None: common M

    pr = cp.cases.case2()
    a2 = cp.ApproximateSimulation(pr.concrete, pr.abstraction, K=pr.K,
                                  L=pr.L)
    rows = a2.pair_report.to_pandas()
    assert rows.columns.tolist() == ["mode_i", "mode_j", "admissible",
                                     "reason"]
    assert len(rows) == len(a2.pair_report.pairs) + \
        len(a2.pair_report.pruned)
    assert sorted(map(tuple, rows.loc[rows["admissible"],
                                      ["mode_i", "mode_j"]].to_numpy()
                      .tolist())) == sorted(a2.pairs)
    assert (rows.loc[~rows["admissible"], "reason"] != "").all()

    m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    sys = cp.PWASystem([m, m], [([[-1.0]], [1.0]), ([[1.0]], [2.0])])
    part = sys.check(domain=cp.Polyhedron([[1.0], [-1.0]], [-5.0, -5.0]))
    t = part.to_pandas()
    assert t.columns.tolist() == ["problem", "region", "other_region",
                                  "witness"]
    assert t["problem"].tolist() == ["gap"]
    assert t["witness"][0] == pytest.approx([0.5])


def test_to_pandas_refuses_other_objects():
    with pytest.raises(cp.PWATypeError, match="to_pandas\\(\\) takes") as err:
        cp.to_pandas(42)
    assert isinstance(err.value, TypeError)


def test_to_pandas_without_pandas_names_the_extra(monkeypatch,
                                                  case1_response):
    """A missing pandas is a PWAImportError (also an ImportError) that says
    what to install."""
    import sys
    _, _, resp = case1_response
    monkeypatch.setitem(sys.modules, "pandas", None)     # import fails
    with pytest.raises(cp.PWAImportError, match="ctrl-pwa\\[pandas\\]") as err:
        resp.to_pandas()
    assert isinstance(err.value, ImportError)


def test_old_modes_names_warn_and_agree(case1_response):
    _, _, resp = case1_response
    with pytest.warns(DeprecationWarning, match="active_pairs"):
        old = resp.modes
    assert old is resp.active_pairs and old.shape == (resp.time.size, 2)
    r = two_modes().simulate(2.0, [-1.0], inputs=1.0)
    with pytest.warns(DeprecationWarning, match="active_modes"):
        old = r.modes
    assert old is r.active_modes and old.shape == r.time.shape
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(two_modes().modes) == 2      # PWASystem.modes: no warning
