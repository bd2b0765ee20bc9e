"""The many-mode path end to end at 2,000 modes (issue 23): partition,
pairs, batched LQR gains, constraint generation, proof, and a simulation
across hundreds of strips checked against every bound.  The 10,000-mode
runs are benchmarks (``benchmarks/bench_scale.py --huge``), not tests.

This is the suite's one deliberately large test; its CPU cost is
measured in the issue-23 note (no timing here)."""

import os
import sys

import numpy as np
import control as ct

import ctrl_pwa as cp

from checks import independent_check

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))), "benchmarks"))
import bench_scale  # noqa: E402  (the benchmark's own generator)

NMODES, N = 2000, 3


def test_two_thousand_strips_end_to_end():
    modes, regions, absys, P = bench_scale.random_matched(
        NMODES, N, "strips", seed=1)
    con = cp.PWASystem(modes, regions, disturbance_bound=0.1)
    assert len(con.adjacency.facets) == NMODES - 1       # a chain of strips
    asim = cp.ApproximateSimulation(con, absys, P=P)
    assert asim.pairs == [(i, 0) for i in range(NMODES)]
    # the batched gains against control.lqr (scipy's QZ), every 97th mode
    for i in range(0, NMODES, 97):
        ref = -ct.lqr(con.As[i], con.Bs[i], np.eye(N), np.eye(2))[0]
        assert np.linalg.norm(asim.K[i] - ref) <= 1e-12 * np.linalg.norm(ref)
    cert = asim.certify(lam=0.01)          # auto: constraint generation
    joints = [asim.joint(*p) for p in asim.pairs]
    independent_check(cert, joints)
    # along x_0 across the strips: x_2 moves along d = pinv(P) e_0
    d = np.linalg.pinv(asim.P)[:, 0]
    d /= np.linalg.norm(d)
    x2_0 = -2.9 * d / np.linalg.norm(asim.P[0])
    resp = asim.simulate(0.15, asim.P @ x2_0, x2_0,
                         lambda t: 20.0 * d * np.cos(0.5 * t),
                         max_switches=5000)
    assert str(resp.status) == "completed"
    switches = np.count_nonzero(np.diff(resp.active_pairs[:, 0]) != 0)
    assert switches >= 200
    e = resp.error_norm
    for kind in ("trajectory", "corrected", "paper"):
        assert np.all(e <= resp.bound(kind)), kind
