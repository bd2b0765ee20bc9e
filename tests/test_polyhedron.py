"""Tests of ctrl_pwa.geometry.polyhedron (regions {x : E x >= f}, paper eq.
(1))."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import given, strategies as st  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.geometry import vertices as poly_mod  # noqa: E402
from ctrl_pwa.tolerances import CONTAINS_RTOL  # noqa: E402


def unit_box(n=2):
    return cp.Polyhedron.box(np.zeros(n), np.ones(n))


TRIANGLE = cp.Polyhedron([[1, 0], [0, 1], [-1, -1]], [0, 0, -1])


# -- construction ----------------------------------------------------------
def test_attributes():
    X = cp.Polyhedron([[1, 0], [-1, 0]], [0, -1])
    assert X.dim == 2 and X.nconstraints == 2
    assert X.E.shape == (2, 2) and X.f.shape == (2,)
    assert not X.is_cone
    assert cp.Polyhedron([[1, 1]], [0]).is_cone
    U = cp.Polyhedron.universe(3)
    assert U.dim == 3 and U.nconstraints == 0
    assert "dim=2" in repr(X)
    with pytest.raises(ValueError):
        X.E[0, 0] = 5.0          # read-only


def test_bad_input():
    with pytest.raises(cp.ModelError, match="NaN or inf"):
        cp.Polyhedron([[np.nan, 0]], [0])
    with pytest.raises(cp.ModelError, match="NaN or inf"):
        cp.Polyhedron([[1, 0]], [np.inf])
    with pytest.raises(cp.DimensionError, match="2 rows but f has 3"):
        cp.Polyhedron([[1, 0], [0, 1]], [0, 0, 0])
    with pytest.raises(cp.DimensionError, match="dim=3"):
        cp.Polyhedron([[1, 0]], [0], dim=3)
    with pytest.raises(cp.DimensionError, match="needs dim"):
        cp.Polyhedron([], [])
    with pytest.raises(cp.DimensionError, match="R\\^2"):
        unit_box().contains([1.0, 2.0, 3.0])
    # every error is a ValueError too
    assert issubclass(cp.DimensionError, ValueError)


# -- membership --------------------------------------------------------------
def test_slack_contains_active():
    X = cp.Polyhedron([[1, 0], [0, 1]], [1, 2])
    np.testing.assert_allclose(X.slack([3.0, 1.0]), [2.0, -1.0])
    np.testing.assert_allclose(X.slack([[0, 0], [1, 2]]),
                               [[-1, -2], [0, 0]])
    assert bool(X.contains([1.0, 2.0]))
    assert not bool(X.contains([1.0, 1.99]))
    np.testing.assert_array_equal(
        X.contains([[1, 2], [5, 5], [0, 5]]), [True, True, False])
    np.testing.assert_array_equal(X.active([1.0, 3.0]), [True, False])
    np.testing.assert_array_equal(X.active([[1.0, 2.0]]), [[True, True]])
    assert [1.0, 2.0] in X and [0.0, 0.0] not in X


def test_contains_tolerance_is_relative():
    X = cp.Polyhedron([[1.0]], [1e6])        # x >= 1e6
    assert bool(X.contains([1e6 * (1 - 1e-11)]))
    assert not bool(X.contains([1e6 * (1 - 1e-7)]))
    assert not bool(X.contains([1e6 * (1 - 1e-11)], tol=0.0))


# -- LPs -------------------------------------------------------------------
def test_chebyshev_box():
    c, r = cp.Polyhedron.box([0, 0], [2, 4]).chebyshev_center()
    assert r == pytest.approx(1.0)
    assert c[0] == pytest.approx(1.0)
    assert 1.0 - 1e-9 <= c[1] <= 3.0 + 1e-9


def test_chebyshev_cone_and_empty():
    c, r = cp.Polyhedron([[1, 0], [0, 1]], [0, 0]).chebyshev_center()
    assert r == np.inf and np.all(c >= 1.0 - 1e-9)    # ball of radius 1
    c, r = cp.Polyhedron([[1, 0], [0, 1]], [0, 0]).chebyshev_center(
        max_radius=5.0)
    assert r == np.inf and np.all(c >= 5.0 - 1e-7)
    c, r = cp.Polyhedron([[1.0], [-1.0]], [1.0, 0.0]).chebyshev_center()
    assert c is None and r == -np.inf
    # a bounded set larger than the default cap
    c, r = cp.Polyhedron.box([-5, -5], [5, 5]).chebyshev_center()
    assert r == pytest.approx(5.0)
    c, r = cp.Polyhedron.box([-5, -5], [5, 5]).chebyshev_center(
        max_radius=2.0)
    assert r == pytest.approx(2.0)
    c, r = cp.Polyhedron.universe(2).chebyshev_center()
    assert r == np.inf and c.shape == (2,)


def test_is_empty_and_interior():
    assert cp.Polyhedron([[1.0], [-1.0]], [1.0, 0.0]).is_empty()
    assert not unit_box().is_empty()
    segment = cp.Polyhedron.box([0, 0], [1, 0])          # y == 0
    assert not segment.is_empty()
    assert not segment.has_interior()
    assert unit_box(3).has_interior()
    point = cp.Polyhedron([[1.0], [-1.0]], [2.0, -2.0])   # x == 2
    assert not point.is_empty() and not point.has_interior()
    assert not cp.Polyhedron([[0.0, 0.0]], [1.0]).has_interior()  # 0 >= 1
    assert cp.Polyhedron([[0.0, 0.0]], [1.0]).is_empty()


def test_is_bounded():
    assert unit_box(3).is_bounded()
    assert TRIANGLE.is_bounded()
    assert not cp.Polyhedron([[1, 0], [-1, 0]], [0, -1]).is_bounded()
    assert not cp.Polyhedron.universe(2).is_bounded()
    assert cp.Polyhedron([[1.0], [-1.0]], [1.0, 0.0]).is_bounded()   # empty


def test_intersect():
    X = cp.Polyhedron([[1, 0]], [0]).intersect(cp.Polyhedron([[0, 1]], [0]))
    assert X.nconstraints == 2
    assert bool(X.contains([1, 1])) and not bool(X.contains([1, -1]))
    with pytest.raises(cp.DimensionError, match="R\\^2 and R\\^3"):
        X.intersect(unit_box(3))
    with pytest.raises(TypeError):
        X.intersect("box")


# -- vertices ------------------------------------------------------------------
def _as_set(V):
    return sorted(tuple(np.round(v, 8) + 0.0) for v in V)


def test_vertices_box_and_triangle():
    V = unit_box(2).vertices()
    assert _as_set(V) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    V3 = unit_box(3).vertices()
    assert V3.shape == (8, 3)
    assert _as_set(V3) == sorted(
        tuple(float(b) for b in bits) for bits in np.ndindex(2, 2, 2))
    VT = TRIANGLE.vertices()
    np.testing.assert_allclose(VT, [[0, 0], [1, 0], [0, 1]], atol=1e-12)


def test_vertices_ccw_order_2d():
    # regular hexagon with redundant rows
    ang = np.arange(6) * np.pi / 3
    E = -np.c_[np.cos(ang), np.sin(ang)]
    X = cp.Polyhedron(np.vstack([E, E]), -np.ones(12))
    V = X.vertices()
    assert V.shape == (6, 2)
    c = V.mean(axis=0)
    a = np.unwrap(np.arctan2(V[:, 1] - c[1], V[:, 0] - c[0]))
    assert np.all(np.diff(a) > 0)


def test_vertices_unbounded_needs_box():
    Q = cp.Polyhedron([[1, 0], [0, 1]], [0, 0])
    with pytest.raises(cp.RegionError, match="pass box"):
        Q.vertices()
    V = Q.vertices(box=(-1, 2))
    assert _as_set(V) == [(0, 0), (0, 2), (2, 0), (2, 2)]
    V = Q.vertices(box=([-1, -1], [3, 1]))
    assert _as_set(V) == [(0, 0), (0, 1), (3, 0), (3, 1)]
    with pytest.raises(cp.DimensionError):
        Q.vertices(box=([0, 0, 0], [1, 1, 1]))
    with pytest.raises(cp.DimensionError, match="lo > hi"):
        Q.vertices(box=(1, -1))


def test_vertices_empty_and_lower_dimensional():
    V = cp.Polyhedron([[1.0, 0], [-1.0, 0]], [1.0, 0.0]).vertices(box=(-1, 1))
    assert V.shape == (0, 2)
    seg = cp.Polyhedron.box([0, 0], [1, 0])
    assert _as_set(seg.vertices()) == [(0, 0), (1, 0)]
    # box not meeting the set
    assert unit_box().vertices(box=(5, 6)).shape == (0, 2)


def test_vertices_halfspace_fallback(monkeypatch):
    monkeypatch.setattr(poly_mod, "_MAX_VERTEX_SUBSETS", 0)
    V = unit_box(3).vertices()
    assert _as_set(V) == sorted(
        tuple(float(b) for b in bits) for bits in np.ndindex(2, 2, 2))


# -- plot ----------------------------------------------------------------------
def test_plot_returns_polygon():
    fig, ax = plt.subplots()
    patch = TRIANGLE.plot(ax=ax, facecolor="C1", alpha=0.5)
    assert isinstance(patch, Polygon)
    xy = patch.get_xy()
    assert _as_set(xy[:-1]) == [(0, 0), (0, 1), (1, 0)]
    assert patch in ax.patches
    plt.close(fig)


def test_plot_unbounded_default_box_and_axis_limits():
    fig, ax = plt.subplots()
    half = cp.Polyhedron([[1.0, 0.0]], [0.0])          # x >= 0
    patch = half.plot(ax=ax)
    xy = patch.get_xy()
    assert xy[:, 0].min() == pytest.approx(0.0)
    assert xy[:, 0].max() == pytest.approx(10.0)
    assert xy[:, 1].min() == pytest.approx(-10.0)
    plt.close(fig)
    fig, ax = plt.subplots()
    ax.set_xlim(-1, 3)
    ax.set_ylim(-2, 2)
    xy = half.plot(ax=ax, color="r").get_xy()
    assert xy[:, 0].max() == pytest.approx(3.0)
    assert xy[:, 1].max() == pytest.approx(2.0)
    plt.close(fig)


def test_plot_projection_and_1d():
    fig, ax = plt.subplots()
    cube = cp.Polyhedron.box([0, 1, 2], [1, 3, 5])
    xy = cube.plot(ax=ax, dims=(1, 2)).get_xy()
    assert _as_set(xy[:-1]) == [(1, 2), (1, 5), (3, 2), (3, 5)]
    with pytest.raises(cp.DimensionError, match="dims"):
        cube.plot(ax=ax, dims=(0, 0))
    interval = cp.Polyhedron([[1.0], [-1.0]], [-1.0, -2.0])    # [-1, 2]
    xy = interval.plot(ax=ax).get_xy()
    assert xy[:, 0].min() == pytest.approx(-1.0)
    assert xy[:, 0].max() == pytest.approx(2.0)
    empty = cp.Polyhedron([[1.0, 0], [-1.0, 0]], [1.0, 0.0])
    assert empty.plot(ax=ax, box=(-1, 1)) is None
    plt.close(fig)


# -- property: contains agrees with the documented rule ------------------------
@st.composite
def poly_and_points(draw):
    n = draw(st.integers(1, 3))
    b = draw(st.integers(1, 4))
    E = np.array(draw(st.lists(st.lists(st.integers(-3, 3), min_size=n,
                                        max_size=n),
                               min_size=b, max_size=b)), dtype=float)
    f = np.array(draw(st.lists(st.integers(-5, 5), min_size=b, max_size=b)),
                 dtype=float)
    X = np.array(draw(st.lists(
        st.lists(st.floats(-10, 10, allow_nan=False), min_size=n, max_size=n),
        min_size=1, max_size=8)), dtype=float)
    return E, f, X


@given(poly_and_points())
def test_contains_matches_direct_evaluation(data):
    E, f, X = data
    P = cp.Polyhedron(E, f)
    got = P.contains(X)
    # documented scale: max(1, |f_k|, ||E_k|| ||x||) per row
    scale = np.maximum(np.maximum(1.0, np.abs(f)),
                       np.linalg.norm(X, axis=1)[:, None]
                       * np.linalg.norm(E, axis=1)[None, :])
    direct = np.all(X @ E.T >= f - CONTAINS_RTOL * scale, axis=1)
    np.testing.assert_array_equal(got, direct)
    for x, g in zip(X, got):
        assert bool(P.contains(x)) == bool(g)
    # points clearly inside / outside (margin 1e-6 relative) are right
    s = (X @ E.T - f) / scale
    clearly_in = np.all(s > 1e-6, axis=1)
    clearly_out = np.any(s < -1e-6, axis=1)
    assert np.all(got[clearly_in])
    assert not np.any(got[clearly_out])


@given(poly_and_points())
def test_chebyshev_center_is_inside(data):
    E, f, _ = data
    P = cp.Polyhedron(E, f)
    c, r = P.chebyshev_center()
    if c is None:
        assert r == -np.inf and P.is_empty()
    else:
        assert bool(P.contains(c, tol=1e-7)) and r >= 0


# -- closed-form Chebyshev ball of products of orthogonal intervals ----------
def _random_product(rng, n):
    """A product of intervals in a random orthonormal frame, with rows
    scaled, repeated looser (redundant parallel rows) and shuffled; some
    directions bounded on one side only."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    rows, rhs = [], []
    for d in range(int(rng.integers(1, n + 1))):
        u = Q[:, d]
        lo = rng.uniform(-3, 1)
        hi = lo + rng.uniform(0.05, 4)
        kind = rng.integers(3)          # two-sided, lower only, upper only
        for copy in range(int(rng.integers(1, 3))):
            s = rng.uniform(0.1, 10)
            loose = 0.0 if copy == 0 else rng.uniform(0.1, 1)
            if kind in (0, 1):          # u'x >= lo (a copy: >= lo - loose)
                rows.append(s * u)
                rhs.append(s * (lo - loose))
            if kind in (0, 2):          # u'x <= hi
                rows.append(-s * u)
                rhs.append(-s * (hi + loose))
    perm = rng.permutation(len(rows))
    return cp.Polyhedron(np.array(rows)[perm], np.array(rhs)[perm])


@pytest.mark.parametrize("seed", range(40))
def test_product_chebyshev_equals_the_lp(seed):
    rng = np.random.default_rng(seed)
    P = _random_product(rng, int(rng.integers(1, 6)))
    fast = P.product_chebyshev()
    assert fast is not None
    c, r = fast
    c_lp, r_lp = P.chebyshev_center()          # the LP
    if np.isinf(r_lp):
        assert np.isinf(r)
        r_in = 1.0                             # the cap's ball
    else:
        assert r == pytest.approx(r_lp, rel=1e-9, abs=1e-12)
        r_in = r
    # the ball of that radius around the closed-form centre is inside
    slack = P.E @ c - np.linalg.norm(P.E, axis=1) * r_in - P.f
    assert np.all(slack >= -1e-9 * (1 + np.abs(P.f)))
    # and the interior decision is the LP's
    assert (P.interior_witness()[0] is not None) == (r_lp > 1e-9)


def test_product_chebyshev_leaves_other_sets_to_the_lp():
    rng = np.random.default_rng(7)
    for _ in range(20):                       # generic polytopes
        E = rng.standard_normal((5, 3))
        assert cp.Polyhedron(E, -np.ones(5)).product_chebyshev() is None
    # empty and thin boxes: None, and the LP says empty / no interior
    empty = cp.Polyhedron([[1.0, 0], [-1.0, 0]], [1.0, 0.0])
    assert empty.product_chebyshev() is None and empty.is_empty()
    thin = cp.Polyhedron.box([0, 0], [1, 0])
    assert thin.product_chebyshev() is None
    assert thin.interior_witness()[0] is None
    # a zero row is left to the LP
    assert cp.Polyhedron([[0.0, 0.0], [1.0, 0.0]], [-1.0, 0.0]) \
        .product_chebyshev() is None
