"""Benchmark: the cost of `plan` with error-box rows, new vs old form.

Not a test.  Run with ``python benchmarks/bench_plan.py`` from the
repository root (about a minute on one idle core).

`plan` rebuilds its convex program in every round that adds error-box
rows (a model from `pwa_from_nonlinear`).  The rows are built as a few
stacked cvxpy expressions (the default) or, as before, one cvxpy expression
per row (``BoxHypothesis.rowwise = True``, the baseline); both are timed
in the same process (CPU time, best of ``--repeat``) and their plans
compared (largest absolute difference of the samples, margins, bounds and
box slack; the rounds and the guarantee text must be equal).

* Case 1 (paper gains, the task of examples/reproduce_paper.py with the
  fallback radius 0.8): no error box, so both forms run the same code;
  printed as the control.
* The drone of docs/tutorials/guaranteed_plan.md (3 x 3 velocity cells,
  error box enforced, margin "trajectory", 20 steps, T = 10).
"""

import argparse
import time

import control as ct
import numpy as np

import ctrl_pwa as cp
from ctrl_pwa.hierarchy.hypotheses import BoxHypothesis


def case1_task():
    case = cp.cases.case1()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    asim.certify()
    obstacles = [((0.0, 1.5), 0.4),
                 cp.Polyhedron([[-1.0, -1.0], [1.0, -1.0]], [0.0, 0.0])]
    return lambda: asim.plan(case.x2_0, (case.target[0], 0.8), case.T,
                             obstacles=obstacles, x1_0=case.x1_0)


def drone_task():
    """The plant, model and task of docs/tutorials/guaranteed_plan.md."""
    m, k_drag, g = 1.5, 0.1, 9.81

    def upd(t, x, u, params):
        v = x[2:]
        speed = np.hypot(v[0], v[1])
        return np.array([v[0], v[1], (u[0] - k_drag * speed * v[0]) / m,
                         (u[1] - k_drag * speed * v[1]) / m - g])

    drone = ct.nlsys(upd, lambda t, x, u, params: x[:2], states=4,
                     inputs=2, outputs=2, name="drone")
    edges = np.linspace(-2.0, 2.0, 4)
    H = np.zeros((4, 6, 6))
    H[2, 2:4, 2:4] = k_drag / m * np.array([[2.0, 1.0], [1.0, 1.0]])
    H[3, 2:4, 2:4] = k_drag / m * np.array([[1.0, 1.0], [1.0, 2.0]])
    model = cp.pwa_from_nonlinear(
        drone, [edges, edges], coords=(2, 3), bounded=True,
        u_range=([-15.0, 0.0], [15.0, 40.0]), independent_of=(0, 1),
        hessian_bound=H, disturbance_bound=0.2,
        disturbance_matrix=np.vstack([np.zeros((2, 2)), np.eye(2)]),
        disturbance_rows="auto")
    Z, Id = np.zeros((2, 2)), np.eye(2)
    pm = ct.ss(np.block([[Z, Id], [Z, Z]]), np.vstack([Z, Id]),
               np.hstack([Id, Z]), Z)
    K = [m * (np.hstack([-16.0 * Id, -8.0 * Id]) - model.A(i)[2:])
         for i in range(model.nmodes)]
    asim = cp.ApproximateSimulation(model, pm, P=np.eye(4), K=K,
                                    L=np.hstack([-4.0 * Id, -4.0 * Id]))
    asim.certify(lam=3.0, s_procedure=False, ubar_sup=1.0, x2_sup=1.0)
    return lambda: asim.plan(np.zeros(4), (np.array([1.5, 0.5]), 0.3),
                             10.0, steps=20)


def timed(fn, rowwise, repeat):
    BoxHypothesis.rowwise = rowwise
    try:
        best, out = np.inf, None
        for _ in range(repeat):
            c0 = time.process_time()
            out = fn()
            best = min(best, time.process_time() - c0)
        return best, out
    finally:
        BoxHypothesis.rowwise = False


def compare(p, q):
    """Largest absolute differences of two plans."""
    d = {"samples": np.abs(p.samples[1] - q.samples[1]).max(),
         "margin": abs(p.margin - q.margin),
         "obstacle_margin": np.abs(p.obstacle_margin
                                   - q.obstacle_margin).max(),
         "bound": np.abs(p.bound - q.bound).max()}
    if p.error_box_slack is not None:
        d["error_box_slack"] = abs(p.error_box_slack - q.error_box_slack)
    same = p.iterations == q.iterations and p.guarantee == q.guarantee
    return d, same, float(np.abs(q.samples[1]).max())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    import cvxpy  # the import cost outside the timings
    del cvxpy
    for name, make in (("case1", case1_task), ("drone", drone_task)):
        fn = make()
        t_old, p_old = timed(fn, True, args.repeat)
        t_new, p_new = timed(fn, False, args.repeat)
        d, same, scale = compare(p_new, p_old)
        print(f"{name}: plan CPU old (one expression per box row) "
              f"{t_old:.2f} s, new (stacked rows) {t_new:.2f} s, ratio "
              f"{t_old / t_new:.2f}; rounds {p_new.iterations}; rounds and "
              f"guarantee equal: {same}")
        print("  max abs difference new - old: " + ", ".join(
            f"{k} {v:.2g}" for k, v in d.items())
            + f" (max abs sample {scale:.3g})")


if __name__ == "__main__":
    main()
