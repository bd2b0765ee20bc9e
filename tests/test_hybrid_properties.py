"""Property tests of the hybrid simulator against closed-form answers."""

import numpy as np
import control as ct
from hypothesis import given, settings, strategies as st

import ctrl_pwa as cp

#: The located switch times must match the closed form this well (issue:
#: crossings located to 1e-8 and better).
CROSSING_ATOL = 1e-8


def strip_chain(breaks, speeds):
    """1-D PWA system: strip k = [breaks[k-1], breaks[k]] moves with the
    constant speed speeds[k] > 0 (x' = speeds[k])."""
    edges = [-np.inf] + list(breaks) + [np.inf]
    regions = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        E, f = [], []
        if np.isfinite(lo):
            E.append([1.0]); f.append(lo)
        if np.isfinite(hi):
            E.append([-1.0]); f.append(-hi)
        regions.append(cp.Polyhedron(E, f))
    mode = ct.ss([[0.0]], [[0.0]], [[1.0]], [[0.0]])
    return cp.PWASystem([mode] * len(regions), regions,
                        offsets=[[v] for v in speeds])


@settings(max_examples=25)
@given(gaps=st.lists(st.floats(0.2, 2.0), min_size=1, max_size=4),
       speeds=st.lists(st.floats(0.3, 3.0), min_size=5, max_size=5),
       x0=st.floats(-1.0, -0.1))
def test_strip_crossing_times_match_closed_form(gaps, speeds, x0):
    breaks = np.cumsum(gaps)
    speeds = speeds[:len(breaks) + 1]
    sys = strip_chain(breaks, speeds)
    t_expected = []
    t = (breaks[0] - x0) / speeds[0]
    t_expected.append(t)
    for k in range(1, len(breaks)):
        t += (breaks[k] - breaks[k - 1]) / speeds[k]
        t_expected.append(t)
    T = t_expected[-1] + 0.5
    resp = sys.simulate(T, [x0])
    crossings = [s for s in resp.switches if s.kind == "crossing"]
    assert [(s.from_mode, s.to_mode) for s in crossings] == [
        (k, k + 1) for k in range(len(breaks))]
    assert np.allclose([s.time for s in crossings], t_expected,
                       atol=CROSSING_ATOL, rtol=0)
    x_final = breaks[-1] + speeds[len(breaks)] * (T - t_expected[-1])
    assert abs(resp.states[0, -1] - x_final) < 1e-7


@settings(max_examples=25)
@given(angle=st.floats(0.0, 2 * np.pi), speed=st.floats(0.5, 3.0),
       dist=st.floats(0.1, 2.0))
def test_plane_crossing_in_any_direction(angle, speed, dist):
    """Half-planes {n.x >= 0} / {n.x <= 0} with a random normal; a constant
    velocity -speed*n from n.x = dist crosses at t = dist / speed."""
    n = np.array([np.cos(angle), np.sin(angle)])
    mode = ct.ss(np.zeros((2, 2)), np.zeros((2, 1)), np.eye(2), 0)
    regions = [cp.Polyhedron([n], [0.0]), cp.Polyhedron([-n], [0.0])]
    v = -speed * n
    sys = cp.PWASystem([mode, mode], regions, offsets=[v, v])
    x0 = dist * n + 0.3 * np.array([-n[1], n[0]])
    resp = sys.simulate(dist / speed + 1.0, x0)
    (sw,) = [s for s in resp.switches if s.kind == "crossing"]
    assert (sw.from_mode, sw.to_mode) == (0, 1)
    assert abs(sw.time - dist / speed) < CROSSING_ATOL
    assert np.allclose(resp.states[:, -1], x0 + v * (dist / speed + 1.0),
                       atol=1e-7)
