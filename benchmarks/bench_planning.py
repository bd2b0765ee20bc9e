"""Benchmark: guaranteed planning (`ApproximateSimulation.plan`).

Not a test.  Run with ``python benchmarks/bench_planning.py`` from the
repository root (about a minute; ``--profile`` adds a cProfile listing of
one planning call, ``--repeat N`` changes the best-of count).

It prints

(a) planning time on Case 1 (paper gains) from the start disc to the
    target disc (radius 0.8) with one obstacle in the middle region, the
    disc ((0, 1.5), 0.4), with and without the sector the paper's
    partition leaves uncovered (p2 <= -|p1|, which y_1 must avoid too),
    for margin="trajectory" (the iteration) and a fixed numeric margin
    (one convex program).  The baseline is what a user would write
    instead: one hand-made cvxpy program of the same size (exact ZOH
    dynamics, the target disc shrunk by a fixed margin, the obstacle
    avoided at the samples through one half-space chosen by hand, minimum
    input energy), built and solved in the same process.  The cvxpy import
    is done before the timings.
(b) the smallest target radius that `plan` certifies on each paper case
    with the paper's gains (bisection on the radius, target centre and
    start as in the paper's set-up; radius resolution 0.005), for the
    lambda-searched certificate and, on Case 1, for a few fixed lambdas.
"""

import argparse
import cProfile
import io
import pstats
import time

import numpy as np
from scipy.linalg import expm

import ctrl_pwa as cp

DISC = (np.array([0.0, 1.5]), 0.4)
SECTOR = cp.Polyhedron([[-1.0, -1.0], [1.0, -1.0]], [0.0, 0.0])


def best_of(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def baseline(case, steps, margin):
    """A hand-made cvxpy plan: same size, sampled avoidance, one facet."""
    import cvxpy as cvx
    h = case.T / steps
    A, G = -np.eye(2), np.eye(2)
    Z = np.zeros((4, 4))
    Z[:2, :2], Z[:2, 2:] = A, G
    Phi = expm(Z * h)
    Ad, Bd = Phi[:2, :2], Phi[:2, 2:]
    X = cvx.Variable((2, steps + 1))
    U = cvx.Variable((2, steps))
    c, r = DISC
    cons = [X[:, 0] == case.x2_0,
            X[:, 1:] == Ad @ X[:, :-1] + Bd @ U,
            cvx.norm(X[:, -1] - case.target[0]) <= 0.8 - margin,
            X[1, :] >= c[1] + r + margin]          # stay above the disc
    prob = cvx.Problem(cvx.Minimize(cvx.sum_squares(U)), cons)
    prob.solve(solver="CLARABEL")
    return prob.status


def smallest_radius(asim, case, steps, lo=0.0, hi=None, tol=0.005):
    """Bisection on the target radius for a certified plan."""
    def ok(r):
        try:
            asim.plan(case.x2_0, (case.target[0], r), case.T,
                      x1_0=case.x1_0, steps=steps)
            return True
        except cp.PlanningError:
            return False
    hi = hi or 1.0
    while not ok(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args(argv)
    import cvxpy  # noqa: F401  (import cost kept out of the timings)

    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    t0 = time.perf_counter()
    cert = asim.certify(ubar_sup=3.5, x2_sup=3.1)
    print(f"case1: certify (lambda search) {time.perf_counter() - t0:.2f} s,"
          f" lambda = {cert.lam:.4g}")
    target = (case.target[0], 0.8)
    steps = 100
    tb, _ = best_of(lambda: baseline(case, steps, 0.6), args.repeat)
    print(f"baseline: one hand-made cvxpy program ({steps} steps): "
          f"{tb * 1e3:.0f} ms")
    for name, obstacles in (("disc", [DISC]),
                            ("disc + uncovered sector", [DISC, SECTOR])):
        for margin in ("trajectory", 0.6):
            t, p = best_of(lambda: asim.plan(
                case.x2_0, target, case.T, obstacles=obstacles,
                margin=margin, x1_0=case.x1_0, steps=steps), args.repeat)
            print(f"case1 plan, {name:24s} margin={margin!s:10s}: "
                  f"{t:6.3f} s  ratio to baseline {t / tb:5.1f}  "
                  f"({p.iterations} rounds, margin at T {p.margin:.4f}, "
                  f"max obstacle margin {p.obstacle_margin.max():.4f}, "
                  f"certified {p.certified})")
    if args.profile:
        pr = cProfile.Profile()
        pr.enable()
        asim.plan(case.x2_0, target, case.T, obstacles=[DISC],
                  x1_0=case.x1_0, steps=steps)
        pr.disable()
        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats("cumulative").print_stats(20)
        print(s.getvalue())

    t0 = time.perf_counter()
    r1 = smallest_radius(asim, case, steps, hi=0.8)
    print(f"case1: smallest certified target radius {r1:.3f} (paper: 0.3; "
          f"{time.perf_counter() - t0:.1f} s)")
    i = case.concrete.mode(np.concatenate([case.target[0], np.zeros(4)]))
    A, B, C = case.concrete.As[i], case.concrete.Bs[i], case.concrete.Cs[i]
    push = case.disturbance_bound * np.linalg.norm(
        C @ np.linalg.inv(A + B @ asim.K[i]), 2)
    print(f"case1: lower bound for any guarantee (steady state of the "
          f"worst constant push): {push:.3f}")
    # the certificate matters: the lambda search minimises the corrected
    # bound for the main job's weights, not the floor at the target
    for lam in (1.8, 1.9, 1.95):
        asim.certify(lam=lam)
        r = smallest_radius(asim, case, steps, hi=0.8)
        print(f"case1: lambda = {lam}: smallest certified target radius "
              f"{r:.3f}")
    case2 = cp.cases.case2()
    asim2 = cp.ApproximateSimulation(case2.concrete, case2.abstraction,
                                     K=case2.K, L=case2.L)
    asim2.certify(ubar_sup=5.0, x2_sup=2.6)
    t0 = time.perf_counter()
    p2 = asim2.plan(case2.x2_0, (case2.target[0], 3.0), case2.T,
                    x1_0=case2.x1_0, steps=steps)
    print(f"case2: plan through {len(p2.corridor)} abstraction regions in "
          f"{time.perf_counter() - t0:.2f} s")
    t0 = time.perf_counter()
    r2 = smallest_radius(asim2, case2, steps, hi=3.0)
    print(f"case2: smallest certified target radius {r2:.3f} (paper: 0.3; "
          f"{time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
