"""Tests of ctrl_pwa.systems.pwa.PWASystem (paper eq. (1))."""

import matplotlib

matplotlib.use("Agg")

import control as ct  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import given, strategies as st  # noqa: E402

import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.systems import pwa as pwa_mod  # noqa: E402

LEFT = ([[-1.0]], [0.0])      # x <= 0
RIGHT = ([[1.0]], [0.0])      # x >= 0


def ss1(a=-1.0, b=1.0, c=1.0, d=0.0, dt=0):
    return ct.ss([[a]], [[b]], [[c]], [[d]], dt=dt)


def ss2(A=None, B=None, C=None, D=None):
    A = -np.eye(2) if A is None else A
    B = np.array([[0.0], [1.0]]) if B is None else B
    C = np.array([[1.0, 0.0]]) if C is None else C
    D = np.zeros((1, 1)) if D is None else D
    return ct.ss(A, B, C, D)


def halfplanes():
    """Two modes on x_0 <= 0 and x_0 >= 0 in R^2."""
    return [([[-1.0, 0.0]], [0.0]), ([[1.0, 0.0]], [0.0])]


def strips(breaks, n=1, axis=0):
    """Strips of coordinate ``axis`` between sorted breakpoints."""
    e = np.zeros(n)
    e[axis] = 1.0
    regs = [cp.Polyhedron([-e], [-breaks[0]])]
    for a, b in zip(breaks[:-1], breaks[1:]):
        regs.append(cp.Polyhedron([e, -e], [a, -b]))
    regs.append(cp.Polyhedron([e], [breaks[-1]]))
    return regs


def case2_strips():
    return strips([-1.5, -0.5, 0.5, 1.5], n=4, axis=0)


def case2_mode():
    A = np.block([[np.eye(2), np.eye(2)], [np.zeros((2, 2)), np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    return ct.ss(A, B, C, np.zeros((2, 2)))


# -- construction ----------------------------------------------------------
def test_construction_and_attributes():
    m0 = ss2(A=[[-1.0, 2.0], [0.0, -3.0]])
    m1 = ss2(A=-2 * np.eye(2), C=[[0.0, 1.0]])
    sys = cp.PWASystem([m0, m1], halfplanes(), offsets=[[1.0, 0.0], [0, 2]],
                       disturbance_bound=[0.1, 0.2], name="hp")
    assert isinstance(sys, ct.NonlinearIOSystem)
    assert (sys.nmodes, sys.nstates, sys.ninputs, sys.noutputs) == (2, 2, 1, 1)
    assert sys.name == "hp"
    assert all(isinstance(m, ct.StateSpace) for m in sys.modes)
    assert all(isinstance(R, cp.Polyhedron) for R in sys.regions)
    np.testing.assert_array_equal(sys.A(0), [[-1, 2], [0, -3]])
    np.testing.assert_array_equal(sys.As[1], -2 * np.eye(2))
    np.testing.assert_array_equal(sys.B(1), [[0], [1]])
    np.testing.assert_array_equal(sys.Cs[1], [[0, 1]])
    assert len(sys.Bs) == len(sys.Cs) == 2
    np.testing.assert_array_equal(sys.offsets[1], [0, 2])
    assert sys.offsets[0].shape == (2,)
    assert isinstance(sys.disturbance_bound, np.ndarray)
    np.testing.assert_array_equal(sys.disturbance_bound, [0.1, 0.2])
    assert sys.is_cone
    assert "nmodes=2" in repr(sys) and "hp" in repr(sys)
    assert "2 modes" in str(sys)


def test_defaults():
    sys = cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT])
    np.testing.assert_array_equal(sys.disturbance_bound, [0.0, 0.0])
    assert all(np.all(c == 0) for c in sys.offsets)
    sys = cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT], disturbance_bound=0.3)
    np.testing.assert_array_equal(sys.disturbance_bound, [0.3, 0.3])
    assert not cp.PWASystem([ss1(), ss1()],
                            [([[-1.0]], [-1.0]), ([[1.0]], [1.0])]).is_cone


def test_case2_strips_construct():
    sys = cp.PWASystem([case2_mode()] * 5, case2_strips(),
                       disturbance_bound=0.15 * 2)
    assert (sys.nmodes, sys.nstates, sys.ninputs, sys.noutputs) == (5, 4, 2, 2)
    assert [sys.mode([p, 0, 0, 0]) for p in (-3, -1, 0, 1, 3)] == \
        [0, 1, 2, 3, 4]
    assert not sys.is_cone


# -- python-control integration ------------------------------------------------
def test_input_output_response_1d_closed_form():
    # x >= 1: dx = -x ; x <= 1: dx = -2x.  From x0 = 2 the switch is at ln 2.
    sys = cp.PWASystem([ss1(a=-2.0), ss1(a=-1.0)],
                       [([[-1.0]], [-1.0]), ([[1.0]], [1.0])])
    T = np.linspace(0, 3, 61)
    resp = ct.input_output_response(
        sys, T, 0, [2.0], solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    t1 = np.log(2.0)
    exact = np.where(T <= t1, 2 * np.exp(-T), np.exp(-2 * (T - t1)))
    np.testing.assert_allclose(resp.states[0], exact, atol=1e-6)
    np.testing.assert_allclose(resp.outputs, exact, atol=1e-6)


def test_input_output_response_2d_affine_and_outputs():
    # In x_0 >= 0: dx = -x + B u + c with c = (1, 0): x_0 -> 1 stays inside.
    c1 = np.array([1.0, 0.0])
    m0 = ss2(C=[[0.0, 1.0]])
    m1 = ss2(C=[[2.0, 0.0]])
    sys = cp.PWASystem([m0, m1], halfplanes(), offsets=[np.zeros(2), c1])
    T = np.linspace(0, 4, 41)
    u = 0.5
    x0 = np.array([3.0, -1.0])
    resp = ct.input_output_response(
        sys, T, u, x0, solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))
    xinf = c1 + np.array([0.0, u])
    exact = xinf[:, None] + (x0 - xinf)[:, None] * np.exp(-T)
    np.testing.assert_allclose(resp.states, exact, atol=1e-7)
    np.testing.assert_allclose(resp.outputs, 2 * exact[0], atol=1e-7)


def test_dynamics_and_output_methods():
    sys = cp.PWASystem([ss1(a=-1.0, c=3.0), ss1(a=-2.0, c=5.0)],
                       [LEFT, RIGHT], offsets=[[1.0], [0.0]])
    assert sys.dynamics(0.0, [-2.0], [0.5]) == pytest.approx([3.5])
    assert sys.dynamics(0.0, [2.0], [0.5]) == pytest.approx([-3.5])
    assert sys.output(0.0, [-2.0], [0.0]) == pytest.approx([-6.0])
    assert sys.output(0.0, [2.0], [0.0]) == pytest.approx([10.0])


def test_input_output_response_outside_raises():
    sys = cp.PWASystem([ss1(a=1.0), ss1(a=1.0)],
                       [([[1.0], [-1.0]], [-1.0, 0.0]),
                        ([[1.0], [-1.0]], [0.0, -1.0])])
    with pytest.raises(cp.OutsideDomainError) as info:
        ct.input_output_response(sys, np.linspace(0, 2, 11), 0, [0.5])
    assert info.value.time is not None and info.value.time > 0
    assert abs(info.value.state[0]) > 1.0 - 1e-6


# -- mode -----------------------------------------------------------------------
def test_mode_and_modes_of():
    sys = cp.PWASystem([ss1(), ss1(), ss1()],
                       strips([-1.0, 1.0]))
    assert sys.mode([-5.0]) == 0
    assert sys.mode([0.0]) == 1
    assert sys.mode([5.0]) == 2
    assert sys.mode([-1.0]) == 0        # shared boundary: lowest index
    assert sys.mode(np.array([1.0])) == 1
    assert sys.modes_of([1.0]) == [1, 2]
    assert sys.modes_of([0.3]) == [1]
    assert sys.mode(0.3) == 1           # scalar accepted for n == 1
    with pytest.raises(cp.DimensionError, match="1 states"):
        sys.mode([0.0, 1.0])


def test_mode_outside_domain_error():
    sys = cp.PWASystem([ss1(), ss1()],
                       [([[1.0], [-1.0]], [-1.0, 0.0]),
                        ([[1.0], [-1.0]], [0.0, -1.0])])
    with pytest.raises(cp.OutsideDomainError) as info:
        sys.mode([3.0])
    err = info.value
    np.testing.assert_array_equal(err.state, [3.0])
    assert err.time is None
    msg = str(err)
    assert "no region" in msg
    assert "region 1" in msg            # nearest region
    assert "violated by 2" in msg
    assert isinstance(err, ValueError)


# -- bad input ------------------------------------------------------------------
@pytest.mark.parametrize("which,bad,text", [
    ("A", np.nan, "mode 1: A contains NaN/inf"),
    ("A", np.inf, "mode 1: A contains NaN/inf"),
    ("B", np.nan, "mode 1: B contains NaN/inf"),
    ("B", -np.inf, "mode 1: B contains NaN/inf"),
    ("C", np.nan, "mode 1: C contains NaN/inf"),
    ("C", np.inf, "mode 1: C contains NaN/inf"),
])
def test_nonfinite_matrices(which, bad, text):
    mats = dict(A=[[-1.0]], B=[[1.0]], C=[[1.0]])
    mats[which] = [[bad]]
    bad_mode = ct.ss(mats["A"], mats["B"], mats["C"], [[0.0]])
    with pytest.raises(cp.ModelError, match=text):
        cp.PWASystem([ss1(), bad_mode], [LEFT, RIGHT])


def test_mismatched_mode_sizes():
    with pytest.raises(cp.DimensionError,
                       match="mode 1 has 2 states, 1 inputs, 1 outputs but "
                             "mode 0 has 1 states"):
        cp.PWASystem([ss1(), ss2()], [LEFT, RIGHT])
    two_in = ct.ss([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]])
    with pytest.raises(cp.DimensionError, match="mode 1 has 1 states, 2 inputs"):
        cp.PWASystem([ss1(), two_in], [LEFT, RIGHT])


def test_wrong_number_of_regions():
    with pytest.raises(cp.DimensionError, match="3 regions for 2 modes"):
        cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT, RIGHT])
    with pytest.raises(cp.DimensionError, match="1 regions for 2 modes"):
        cp.PWASystem([ss1(), ss1()], [LEFT])


def test_region_dimension_mismatch():
    with pytest.raises(cp.DimensionError,
                       match="region 1 lives in R\\^1 but the modes have 2"):
        cp.PWASystem([ss2(), ss2()], [halfplanes()[0], RIGHT])


def test_region_bad_data():
    with pytest.raises(cp.ModelError, match="region 0: E contains NaN"):
        cp.PWASystem([ss1(), ss1()], [([[np.nan]], [0.0]), RIGHT])
    with pytest.raises(cp.DimensionError, match="region 1: E has 1 rows"):
        cp.PWASystem([ss1(), ss1()], [LEFT, ([[1.0]], [0.0, 1.0])])
    with pytest.raises(cp.ModelError, match="region 1 is a str"):
        cp.PWASystem([ss1(), ss1()], [LEFT, "x >= 0"])


def test_nonzero_D():
    with pytest.raises(cp.ModelError, match="mode 1 has D != 0.*set D = 0"):
        cp.PWASystem([ss1(), ss1(d=0.5)], [LEFT, RIGHT])


def test_discrete_time_mode():
    with pytest.raises(cp.ModelError,
                       match=r"mode 1 is discrete-time \(dt=0.1\); give "
                             "continuous-time StateSpace"):
        cp.PWASystem([ss1(), ss1(dt=0.1)], [LEFT, RIGHT])


def test_not_statespace():
    with pytest.raises(cp.ModelError,
                       match="mode 0 is a TransferFunction.*control.ss"):
        cp.PWASystem([ct.tf([1], [1, 1]), ss1()], [LEFT, RIGHT])
    with pytest.raises(cp.ModelError, match="mode 1 is a ndarray"):
        cp.PWASystem([ss1(), np.eye(1)], [LEFT, RIGHT])
    with pytest.raises(cp.ModelError, match="at least one mode"):
        cp.PWASystem([], [])


def test_empty_region():
    with pytest.raises(cp.RegionError,
                       match="region 1 has no interior.*Chebyshev radius "
                             "-inf.*sign convention E x >= f"):
        cp.PWASystem([ss1(), ss1()],
                     [LEFT, ([[1.0], [-1.0]], [1.0, 0.0])])   # x>=1, x<=0
    with pytest.raises(cp.RegionError,
                       match="region 0 has no interior.*radius 0"):
        cp.PWASystem([ss2(), ss2()],
                     [([[0, 1.0], [0, -1.0]], [0, 0]), halfplanes()[1]])


def test_overlapping_regions():
    with pytest.raises(cp.RegionError,
                       match=r"regions 0 and 1 overlap.*point \[0.5\]") as e:
        cp.PWASystem([ss1(), ss1()],
                     [([[1.0], [-1.0]], [-1.0, -1.0]),     # [-1, 1]
                      ([[1.0], [-1.0]], [0.0, -2.0])])      # [0, 2]
    assert "share boundaries" in str(e.value)


def test_bad_offsets_and_bounds():
    with pytest.raises(cp.DimensionError, match="1 offsets for 2 modes"):
        cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT], offsets=[[1.0]])
    with pytest.raises(cp.DimensionError, match="offset 1 .*length 2"):
        cp.PWASystem([ss2(), ss2()], halfplanes(),
                     offsets=[[1.0, 0.0], [1.0, 2.0, 3.0]])
    with pytest.raises(cp.ModelError, match="offset 0 .*NaN/inf"):
        cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT],
                     offsets=[[np.nan], [0.0]])
    with pytest.raises(cp.ModelError, match="mode 1 is -1 < 0"):
        cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT],
                     disturbance_bound=[0.0, -1.0])
    with pytest.raises(cp.DimensionError, match="one bound per mode"):
        cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT],
                     disturbance_bound=[0.0, 1.0, 2.0])
    with pytest.raises(cp.ModelError, match="NaN/inf"):
        cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT],
                     disturbance_bound=np.inf)


# -- check ---------------------------------------------------------------------
def hole_partition():
    """Four regions around the hole (-1, 1)^2."""
    regs = [([[-1.0, 0]], [1.0]),                        # x <= -1
            ([[1.0, 0]], [1.0]),                         # x >= 1
            ([[1.0, 0], [-1, 0], [0, -1]], [-1, -1, 1]),  # |x|<=1, y <= -1
            ([[1.0, 0], [-1, 0], [0, 1]], [-1, -1, 1])]   # |x|<=1, y >= 1
    return cp.PWASystem([ss2()] * 4, regs)


def test_check_finds_hole():
    sys = hole_partition()
    rep = sys.check(domain=cp.Polyhedron.box([-3, -3], [3, 3]))
    assert not rep.ok
    assert rep.empty == [] and rep.overlaps == []
    assert len(rep.gaps) >= 1
    hole = cp.Polyhedron.box([-1, -1], [1, 1])
    for w in rep.gaps:
        assert bool(hole.contains(w))
        assert sys.modes_of(w) == []
    assert "gap" in str(rep)
    # no domain -> no gap check
    assert sys.check().ok
    # the hole also shows in the universe
    assert len(sys.check(domain=cp.Polyhedron.universe(2)).gaps) >= 1


def test_check_case2_strips_no_gaps():
    sys = cp.PWASystem([case2_mode()] * 5, case2_strips())
    rep = sys.check(domain=cp.Polyhedron.box(-5 * np.ones(4), 5 * np.ones(4)))
    assert rep.ok, str(rep)
    assert rep.gaps == [] and rep.overlaps == [] and rep.empty == []
    assert sys.check(domain=cp.Polyhedron.universe(4)).ok
    assert "ok" in str(rep)
    with pytest.raises(cp.DimensionError, match="R\\^2"):
        sys.check(domain=cp.Polyhedron.box([0, 0], [1, 1]))


def test_check_domain_as_tuple():
    sys = cp.PWASystem([ss1(), ss1()], [([[-1.0]], [1.0]), ([[1.0]], [2.0])])
    rep = sys.check(domain=([[1.0], [-1.0]], [-5.0, -5.0]))
    assert len(rep.gaps) == 1 and -1 < rep.gaps[0][0] < 2


def test_report_lists_empty_and_overlaps():
    rep = cp.PartitionReport(empty=[2], overlaps=[(0, 1, np.array([0.5]))])
    assert not rep.ok
    text = str(rep)
    assert "region 2 has no interior" in text
    assert "regions 0 and 1 overlap" in text
    assert cp.PartitionReport().ok


def test_check_helpers_detect_empty_and_overlap():
    from ctrl_pwa.systems import partition as pwa
    regs = [cp.Polyhedron([[1.0], [-1.0]], [-1.0, -1.0]),
            cp.Polyhedron([[1.0], [-1.0]], [0.0, -2.0]),
            cp.Polyhedron([[1.0], [-1.0]], [1.0, 0.0])]
    assert [k for k, _ in pwa.find_empty(regs)] == [2]
    ov = pwa.find_overlaps(regs)
    assert [(i, j) for i, j, _ in ov] == [(0, 1)]
    assert 0 < ov[0][2][0] < 1


# -- hypothesis: strip partitions -----------------------------------------------
@st.composite
def strip_partitions(draw):
    n = draw(st.integers(1, 2))
    axis = draw(st.integers(0, n - 1))
    k = draw(st.integers(1, 4))
    raw = draw(st.lists(st.integers(-40, 40), min_size=k, max_size=k,
                        unique=True))
    breaks = sorted(0.1 * r for r in raw)
    pts = np.array(draw(st.lists(
        st.lists(st.floats(-6, 6, allow_nan=False), min_size=n, max_size=n),
        min_size=1, max_size=6)), dtype=float)
    drop = draw(st.integers(0, k))
    return n, axis, breaks, pts, drop


def _model(n):
    return ss2() if n == 2 else ss1()


@given(strip_partitions())
def test_strip_partitions(data):
    n, axis, breaks, pts, drop = data
    regs = strips(breaks, n=n, axis=axis)
    sys = cp.PWASystem([_model(n)] * len(regs), regs)
    for x in pts:
        i = sys.mode(x)
        assert bool(sys.regions[i].contains(x))
        assert i in sys.modes_of(x) and i == min(sys.modes_of(x))
    domain = cp.Polyhedron.box(-6 * np.ones(n), 6 * np.ones(n))
    rep = sys.check(domain=domain)
    assert rep.ok, str(rep)
    # remove one strip: the gap is found and lies in that strip
    kept = [R for j, R in enumerate(regs) if j != drop]
    sys2 = cp.PWASystem([_model(n)] * len(kept), kept)
    rep2 = sys2.check(domain=domain)
    assert rep2.overlaps == [] and rep2.empty == []
    assert len(rep2.gaps) >= 1
    for w in rep2.gaps:
        assert bool(regs[drop].contains(w)) and bool(domain.contains(w))
        assert sys2.modes_of(w) == []


# -- plotting and simulate ----------------------------------------------------
def test_plot_partition_2d_and_1d():
    fig, ax = plt.subplots()
    sys = cp.PWASystem([case2_mode()] * 5, case2_strips())
    out = sys.plot_partition(ax=ax, bounds=((-3, 3), (-2, 2)))
    assert isinstance(out, ct.ControlPlot) and out.axes[0, 0] is ax
    assert len(ax.patches) == 5
    assert [t.get_text() for t in ax.texts] == ["1", "2", "3", "4", "5"]
    xs = [float(t.get_position()[0]) for t in ax.texts]
    np.testing.assert_allclose(xs, [-2.25, -1, 0, 1, 2.25], atol=1e-9)
    plt.close(fig)

    fig, ax = plt.subplots()
    sys1 = cp.PWASystem([ss1(), ss1(), ss1()], strips([-1.0, 1.0]))
    sys1.plot_partition(ax=ax, labels=False, edgecolor="r")
    assert len(ax.patches) == 3 and len(ax.texts) == 0
    plt.close(fig)

    fig, ax = plt.subplots()
    hole_partition().plot_partition(ax=ax, bounds=(-3, 3))
    assert len(ax.patches) == 4
    plt.close(fig)


def test_simulate_delegates_to_hybrid(monkeypatch):
    calls = {}

    def fake(sys, T, x0, inputs=None, disturbance=None, **opts):
        calls.update(sys=sys, T=T, x0=x0, inputs=inputs,
                     disturbance=disturbance, opts=opts)
        return "response"

    # simulate_pwa lives in ctrl_pwa.systems.pwa_simulation; PWASystem.simulate
    # calls the name bound in ctrl_pwa.systems.pwa
    monkeypatch.setattr(pwa_mod, "simulate_pwa", fake)
    sys = cp.PWASystem([ss1(), ss1()], [LEFT, RIGHT])
    out = sys.simulate(2.0, [1.0], inputs=0.5, disturbance=0.1,
                       max_switches=3, event_tol=1e-6)
    assert out == "response"
    assert calls["sys"] is sys and calls["T"] == 2.0
    assert calls["inputs"] == 0.5 and calls["disturbance"] == 0.1
    assert calls["opts"] == dict(max_switches=3, event_tol=1e-6)


def test_simulate_with_hybrid_engine():
    # dx = u in x <= 0, dx = 2u in x >= 0; from x = -1 with u = 1 the
    # crossing is at t = 1 and x(2) = 2.
    sys = cp.PWASystem([ss1(a=0.0, b=1.0), ss1(a=0.0, b=2.0)], [LEFT, RIGHT])
    resp = sys.simulate(2.0, [-1.0], inputs=1.0)
    assert isinstance(resp, ct.TimeResponseData)
    assert len(resp.switches) == 1
    sw = resp.switches[0]
    assert (sw.from_mode, sw.to_mode) == (0, 1)
    assert sw.time == pytest.approx(1.0, abs=1e-8)
    assert np.ravel(resp.states)[-1] == pytest.approx(2.0, abs=1e-7)
    assert resp.status == "completed"


def test_mode_hint_must_be_a_mode():
    # a negative hint would silently index the last region
    m = ct.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    sys = cp.PWASystem([m, m], [([[-1.0]], [0.0]), ([[1.0]], [0.0])])
    assert sys.mode([0.0], hint=1) == 1 and sys.mode([0.0]) == 0
    for bad in (-1, 2):
        with pytest.raises(cp.DimensionError, match=f"hint {bad} is not"):
            sys.mode([0.0], hint=bad)


def test_simulate_checks_the_model_once_and_gives_the_same_run():
    # issue 23: the per-mode arrays, regions and neighbour lists are kept
    # in sys.simulation_cache; a duck-typed copy (no cache) is the
    # independent run
    from types import SimpleNamespace
    m0 = ct.ss([[-1.0, 0.0], [0.0, -2.0]], [[1.0], [0.0]], np.eye(2), 0)
    m1 = ct.ss([[-1.0, 1.0], [0.0, -2.0]], [[2.0], [1.0]], np.eye(2), 0)
    sys_ = cp.PWASystem([m0, m1], [([[-1.0, 0.0]], [0.0]),
                                   ([[1.0, 0.0]], [0.0])],
                        offsets=[[1.0, 0.0], [0.5, 0.0]])
    assert sys_.simulation_cache == {}
    first = sys_.simulate(3.0, [-1.0, 0.5], inputs=lambda t: [np.sin(t)])
    model = sys_.simulation_cache["model"]
    again = sys_.simulate(3.0, [-1.0, 0.5], inputs=lambda t: [np.sin(t)])
    assert sys_.simulation_cache["model"] is model
    duck = SimpleNamespace(
        As=sys_.As, Bs=sys_.Bs, Cs=sys_.Cs, offsets=sys_.offsets,
        regions=list(sys_.regions), nstates=2, ninputs=1, noutputs=2,
        name="duck")
    fresh = cp.simulate_pwa(duck, 3.0, [-1.0, 0.5],
                         inputs=lambda t: [np.sin(t)])
    assert len(first.switches) >= 1
    for r in (again, fresh):
        assert np.array_equal(r.time, first.time)
        assert np.array_equal(r.states, first.states)
        assert [s.time for s in r.switches] == [s.time for s in
                                                first.switches]


def test_simulate_option_errors_name_only_the_options_it_takes():
    sysc = cp.cases.case1().concrete
    with pytest.raises(cp.SimulationError) as err:
        sysc.simulate(1.0, np.zeros(6), mode_labels=["a", "b", "c"])
    assert "simulate_hybrid" in str(err.value)
    with pytest.raises(cp.SimulationError) as err:
        sysc.simulate(1.0, np.zeros(6), not_an_option=1)
    msg = str(err.value)
    assert "not_an_option" in msg and "rtol" in msg
    assert "mode_labels" not in msg
