"""Benchmark: the planner's trajectory bound over the cells the certified
tube meets (the default) against every pair of the mode (the rule before
issue 21, ``ctrl_pwa.hierarchy.planning.cells.RESTRICT = False``).

Not a test.  Run with ``python benchmarks/bench_plan_cells.py`` from the
repository root (about half a minute on one idle core).

Both rules plan the same task in the same process; printed per task: the
target margin dT, the largest obstacle margin max dk, the bound at T and
its largest value along the plan, the rounds, the mean number of pairs per
interval the bound maximises over (column 1 of ``Plan.candidate_pairs``),
and the plan CPU time (best of ``--repeat``, after one warm-up plan).
Ratios are old / new.

* Case 1: paper gains, lam = 1.9, target radius 0.8, the disc obstacle and
  the uncovered sector (the task of tests/test_planning.py).
* Case 2: lam = 2.0, target radius 2.5 (tests/test_planning.py).
* The drone of docs/tutorials/guaranteed_plan.md (`bench_plan.drone_task`,
  the tutorial's set-up).
* Far cells: Case 1's modes and cones with the disturbance bound raised
  4x in the two cones away from the task, which lies in p_1 >= |p_2|
  (tests/test_planning_cells.py).
"""

import argparse
import time

import numpy as np

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.planning import cells
from bench_plan import drone_task


def case1_task():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=1.9)
    obstacles = [(np.array([0.0, 1.5]), 0.4),
                 cp.Polyhedron([[-1.0, -1.0], [1.0, -1.0]], [0.0, 0.0])]
    return lambda: asim.plan(case.x2_0, (case.target[0], 0.8), case.T,
                             obstacles=obstacles, x1_0=case.x1_0, steps=80)


def case2_task():
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify(lam=2.0)
    return lambda: asim.plan(case.x2_0, (case.target[0], 2.5), case.T,
                             x1_0=case.x1_0, steps=80)


def far_cells_task():
    case = cp.cases.case1()
    d = float(case.disturbance_bound)
    conc = cp.PWASystem(case.concrete.modes, case.concrete.regions,
                        disturbance_bound=[4.0 * d, 4.0 * d, d])
    asim = cp.ApproximateSimulation(conc, case.abstraction, K=case.K,
                                    L=case.L)
    asim.certify(lam=1.9)
    return lambda: asim.plan([3.0, 0.0], ([6.0, 0.0], 3.0), 10.0, steps=40)


def timed(fn, restrict, repeat):
    cells.RESTRICT = restrict
    try:
        fn()                                   # warm-up (cvxpy caches)
        best, out = np.inf, None
        for _ in range(repeat):
            c0 = time.process_time()
            out = fn()
            best = min(best, time.process_time() - c0)
        return best, out
    finally:
        cells.RESTRICT = True


def row(p, t):
    dk = float(p.obstacle_margin.max()) if p.obstacle_margin.size else 0.0
    return dict(dT=p.margin, dk=dk, bT=float(p.bound[-1]),
                bmax=float(p.bound.max()), it=p.iterations,
                pairs=float(p.candidate_pairs[:, 1].mean()), cpu=t)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    tasks = (("case1", case1_task), ("case2", case2_task),
             ("drone", drone_task), ("far cells", far_cells_task))
    for name, make in tasks:
        fn = make()
        t_old, p_old = timed(fn, False, args.repeat)
        t_new, p_new = timed(fn, True, args.repeat)
        o, n = row(p_old, t_old), row(p_new, t_new)
        print(f"{name}: certified old {p_old.certified}, new "
              f"{p_new.certified}; pairs per interval (mode rule "
              f"{p_new.candidate_pairs[:, 0].mean():.2f}) old "
              f"{o['pairs']:.2f}, new {n['pairs']:.2f}")
        for key, label in (("dT", "margin dT"), ("dk", "max dk"),
                           ("bT", "bound at T"), ("bmax", "max bound"),
                           ("cpu", "plan CPU [s]")):
            ratio = (o[key] / n[key]) if n[key] > 0 else float("nan")
            print(f"  {label:>13}: old {o[key]:.6g}  new {n[key]:.6g}  "
                  f"old/new {ratio:.4f}")
        print(f"  {'rounds':>13}: old {o['it']}  new {n['it']}")


if __name__ == "__main__":
    main()
