"""Benchmark: how far a comparison cover of Case 2's window could go with
a perfect enclosure of the pairs (a diagnostic, not a bound).

Not a test.  Run with ``python benchmarks/bench_reach_pair_floor.py``
from the repository root (``--lam`` the certificate's lambda, default
2.062, what the lambda search finds; ``--T`` default 12 s).

The comparison covers of `reach_bound` (Lemmas R7, R8 of the docs page
"Reachable tubes") take the largest d_p and the smallest rate over the
pairs some run can be in.  On Case 2 the only sound set of pairs inside
the window comes from the enclosure {S <= beta}, which meets pair (2, 1)
to the end.  This script replaces that set by the pairs that a few
sampled runs visit (w = 0, the falsified worst case, six constant pushes
of norm 0.3), widened by 0.1 s either side.  That set is NOT proven to
hold every run, so the number it prints is no bound.  It is the floor of
any comparison cover, however good its enclosure: if it is far above the
falsified worst case, the window needs a tube-type cover, not a better
enclosure for the comparison bound.
"""

import argparse
import sys

import numpy as np

sys.path.insert(0, ".")
import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.hierarchy.reach_tube import ReachRun  # noqa: E402
from ctrl_pwa.hierarchy.reach_windows import (comparison_run,  # noqa: E402
                                              entry_storage)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--lam", type=float, default=2.062)
    ap.add_argument("--T", type=float, default=12.0)
    args = ap.parse_args()
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=args.lam)
    dec = cp.pair_decay_rates(cert)
    T = args.T
    rb = asim.reach_bound(T, case.x1_0, case.x2_0, case.ubar, decay=dec)
    fal = asim.falsify(T, case.x1_0, case.x2_0, case.ubar, n_starts=8,
                       max_iter=4, seed=0)
    worst = fal.max_error
    run = ReachRun(asim, rb.nominal, rb.time, 4)
    K = run.K
    seen = np.zeros((K, len(run.pairs)), bool)
    pushes = [None, fal.disturbance]
    for i in (0, 1, 2):
        for s in (0.3, -0.3):
            v = np.zeros(case.concrete.nstates)
            v[i] = s
            pushes.append(v)
    for w in pushes:
        r = asim.simulate(rb.time, case.x1_0, case.x2_0, case.ubar,
                          disturbance=w)
        idx = np.clip(np.searchsorted(r.time, rb.time, side="right") - 1,
                      0, r.time.size - 1)
        q = np.array([run.index[tuple(p)] for p in r.active_pairs[idx]])
        seen[np.arange(K), q[:-1]] = True
        seen[np.arange(K), q[1:]] = True
    wide = seen.copy()
    for s in range(1, int(round(0.1 / run.h)) + 1):
        wide[s:] |= seen[:-s]
        wide[:-s] |= seen[s:]
    print(f"Case 2, lambda = {cert.lam:.4g}, T = {T:g} s, falsified worst "
          f"max ||e|| = {worst:.4f}; reach bound {rb.max_bound:.4f} "
          f"(x{rb.max_bound / worst:.3f}, sound)")
    print("  per-pair rates: "
          + ", ".join(f"{p}: {v:.3f}" for p, v in dec.lam.items()))
    for lab, tb in (("common lambda", asim.trajectory_bound_of(cert)),
                    ("per-pair rates", dec.trajectory_bound())):
        b0 = max(entry_storage(run, cert, 0, np.zeros(run.n),
                               np.zeros(run.n)), float(tb.sqrt_m))
        sound, _ = comparison_run(run, tb, cert, 0, b0, rb.reach_pairs)
        floor, _ = comparison_run(run, tb, cert, 0, b0, wide, passes=1)
        print(f"  {lab}: comparison from t = 0 over the proven pairs "
              f"{sound.max():.4f} (x{sound.max() / worst:.3f}); over the "
              f"pairs the sampled runs visit (not a bound) "
              f"{floor.max():.4f} (x{floor.max() / worst:.3f})")


if __name__ == "__main__":
    main()
