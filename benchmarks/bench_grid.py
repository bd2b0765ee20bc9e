"""Benchmark: PWA models on a box grid (`pwa_from_nonlinear`) and
certifying many similar modes.

Not a test.  Run with ``python benchmarks/bench_grid.py`` from the
repository root (about 20 s).  In one process it prints

(a) construction of the same box partition of the two-link arm
    (``cases.two_link_arm(cells=k)``) as a `GriddedPWASystem` (edges
    checked, no LPs) against the generic ``PWASystem(modes, regions)``
    (an LP per region and per pair of regions), for k = 4 and 7;
(b) ``certify(s_procedure=False)`` (one LMI shared by identical joint
    systems) against the default S-procedure certificate, at k = 3 (9
    pairs), both re-verified; with the bound each gives.
"""

import time

import numpy as np

import ctrl_pwa as cp


def best(fn, repeat=2):
    out, t = None, np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def main():
    print("(a) construction: GriddedPWASystem vs generic PWASystem")
    for k in (4, 7):
        arm = cp.cases.two_link_arm(cells=k)
        c = arm.concrete
        tg, g = best(lambda: cp.GriddedPWASystem(
            c.modes, c.edges, c.coords, bounded=True, offsets=c.offsets,
            disturbance_bound=c.disturbance_bound))
        tp, p = best(lambda: cp.PWASystem(
            c.modes, c.regions, offsets=c.offsets,
            disturbance_bound=c.disturbance_bound), repeat=1)
        same = all(np.array_equal(a.E, b.E) and np.array_equal(a.f, b.f)
                   for a, b in zip(g.regions, p.regions))
        print(f"  {k * k:4d} cells: gridded {tg * 1e3:8.2f} ms, generic "
              f"{tp * 1e3:9.1f} ms, ratio generic/gridded {tp / tg:8.0f}  "
              f"(same regions: {same})")
    print("(b) certify: s_procedure=False vs the S-procedure (default)")
    arm = cp.cases.two_link_arm(cells=3)
    asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction, P=arm.P,
                                    K=arm.K, L=arm.L)
    kw = dict(lam=arm.lam, ubar_sup=arm.ubar_sup, x2_sup=arm.x2_sup)
    tf, cf = best(lambda: asim.certify(s_procedure=False, **kw))
    ts, cs = best(lambda: asim.certify(**kw), repeat=1)
    print(f"  {len(asim.pairs)} pairs: shared LMI {tf:.2f} s (bound "
          f"{cf.bound:.4f}, verified {cf.verify().ok}), S-procedure {ts:.2f} s "
          f"(bound {cs.bound:.4f}, verified {cs.verify().ok}); ratio "
          f"{ts / tf:.1f}")


if __name__ == "__main__":
    main()
