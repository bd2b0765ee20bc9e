"""Benchmark: what the trust work of issue 19 costs and changes.

Not a test.  Run from the repository root::

    python benchmarks/bench_trust.py              # (a) and (b), ~1 min
    python benchmarks/bench_trust.py --scaled     # adds (c), ~10 min

(a) The proven precision (`Certificate.precision`: the certificate proven,
    every gain bounded by a Cholesky proof, the formula rounded up) against
    the float formula (`Certificate.precision_estimate`) on paper Cases 1
    and 2, at lam = 1 and after the lambda search.
(b) The cost of `prove` (cached afterwards) and of the proven gains.
(c) Issue 19's reproducer of a solver failure read as infeasibility: Case
    1 in the units x = T x', T = diag(1, 1, 1e2, 1e2, 1e4, 1e4) (modes
    T^-1 A_i T, T^-1 B_i, C_i T, regions E_i T, disturbance bound c_bar
    in each mode), certified at lam = 1 and with the lambda search; and the
    same without a disturbance, where the bound in both units is the same
    quantity.  With a disturbance it is not: the ball ||c'|| <= c_bar in
    the new units is the ellipsoid with semi-axes c_bar diag(T) in the old
    ones, so the two bounds differ by physics, not by numerics.
"""

import argparse
import os
import sys
import time

import numpy as np

import ctrl_pwa as cp

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))), "tests"))
import paper_cases  # noqa: E402  (tests/paper_cases.py, the one home)

T_SCALE = np.diag([1.0, 1.0, 1e2, 1e2, 1e4, 1e4])


def case1_in_units(T, dbound=None):
    """Case 1 with x = T x' (the reproducer of issue 19, item 8):
    tests/paper_cases.case1_in_units with S = T^-1."""
    cbar = cp.cases.case1().concrete.disturbance_bound \
        if dbound is None else dbound
    return paper_cases.case1_in_units(np.linalg.inv(T),
                                      disturbance_bound=cbar)


def proven_vs_float():
    for name in ("case1", "case2"):
        case = getattr(cp.cases, name)()
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        for lam in (1.0, None):
            cert = asim.certify(lam=lam)
            est, pr = cert.precision_estimate(), cert.precision()
            fresh = cp.Certificate(**{f: getattr(cert, f) for f in (
                "lam", "pairs", "M", "m", "U", "W", "lifted", "structure",
                "solver", "status", "solve_time", "joints")})
            t0 = time.perf_counter()
            fresh.require_proof()
            t1 = time.perf_counter()
            fresh.gains(cert.pairs[0])
            t2 = time.perf_counter()
            fresh.precision()
            t3 = time.perf_counter()
            print(f"{name} lam={'search' if lam is None else lam:<6} "
                  f"(lam {cert.lam:.6g}): float {est:.15g}, proven "
                  f"{pr:.15g}, rel {(pr - est) / est:.3e}; repair eps "
                  f"{cert.repair.eps:g}; prove {t1 - t0:.4f} s, proven "
                  f"gains {t2 - t1:.4f} s, precision again {t3 - t2:.6f} s")


def scaled():
    for label, db in (("c_bar", None), ("no disturbance", 0.0)):
        a0, a1 = case1_in_units(np.eye(6), db), case1_in_units(T_SCALE, db)
        c0 = a0.certify(lam=1.0)
        t0 = time.perf_counter()
        try:
            c1 = a1.certify(lam=1.0)
            print(f"scaled, {label}: lam=1 certifies, bound {c1.bound:.10g}"
                  f" against {c0.bound:.10g} unscaled (rel "
                  f"{(c1.bound - c0.bound) / c0.bound:.3e}), balance "
                  f"{c1.balance is not None}, {time.perf_counter() - t0:.1f}"
                  " s")
        except cp.PWAError as err:
            print(f"scaled, {label}: lam=1 {type(err).__name__}: {err}")
    a1 = case1_in_units(T_SCALE)
    t0 = time.perf_counter()
    c = a1.certify()
    print(f"scaled, c_bar: search reaches lam {c.lam:.6g}, bound "
          f"{c.bound:.6g}, {len(c.search)} solves, "
          f"{time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--scaled", action="store_true")
    args = ap.parse_args()
    proven_vs_float()
    if args.scaled:
        scaled()
