"""Benchmark: ``certify(scale="auto")`` against ``scale=None``, and the
arm's hand ``velocity_scale``.

Not a test.  Run with ``python benchmarks/bench_scale_auto.py`` from the
repository root (``--quick`` skips the paper cases' lambda searches;
about 5 minutes on one idle core otherwise).

For each instance, in the same process, the certify CPU time
(`time.process_time`) and the proven bounds in the user's units:

* ``cert.bound``, the corrected precision with S(0) = 0 (the merit of
  "auto" by default);
* the a-priori precision at the case's initial state (``asim.precision``);
* for the arm, the trajectory bound along the tutorial's run of the true
  arm (docs/tutorials/arm.md: 10 x 10 cells, a sign-switching push of
  0.05 rad/s^2 on the accelerations) and its ratio to the observed error
  (the goal of issue 21: at most 10x).

Instances: paper Case 1 and Case 2 (lambda searched), Case 1 in badly
scaled units x_1 -> diag(1, 1, 1e2, 1e2, 1e4, 1e4) x_1 (issue 19 item 8,
no disturbance, lambda 1), and the two-link arm on the tutorial's grid,
unstructured and structured (``s_procedure=False``, the case's lambda),
with the arm's own hand scaling ``velocity_scale=10`` as a third model.
The hand scaling is a different model, not a different certificate: in
the coordinates (q, q'/10) its unstructured disturbance ball is 10 times
smaller on the velocities, so its bound is for a smaller disturbance set
than the unstructured user-unit model (docs/theory/structured.md,
"Coordinate scaling").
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


def timed(fn):
    c0 = time.process_time()
    out = fn()
    return out, time.process_time() - c0


def case1_in_units(S):
    """tests/paper_cases.case1_in_units, with the start in the new units."""
    case = cp.cases.case1()
    return paper_cases.case1_in_units(S), S @ case.x1_0, case.x2_0


def row(name, variant, asim, cert, cpu, prec, extra=""):
    rec = asim.scale_search
    calls = "" if rec is None else \
        f"{rec.calls:3d} calls {rec.solves:3d} solves"
    best = "" if rec is None else f" best {np.round(rec.best, 4).tolist()}"
    print(f"{name:22s} {variant:18s} bound {cert.bound:.7g}  precision "
          f"{prec:.7g}  cpu {cpu:7.2f} s  {calls}{extra}{best}")


def paper(quick):
    for name, kw in (("case1", {}), ("case2", {})):
        if quick:
            kw = {"lam": 1.0}
        case = getattr(cp.cases, name)()
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        out = {}
        for variant, sc in (("scale=None", None), ("scale='auto'", "auto")):
            cert, cpu = timed(lambda: asim.certify(scale=sc, **kw))
            prec = asim.precision(case.x1_0, case.x2_0, 3.5, 3.1,
                                  certificate=cert)
            out[variant] = (cert.bound, prec, cpu)
            row(name, variant, asim, cert, cpu, prec)
        (b0, p0, t0), (b1, p1, t1) = out.values()
        print(f"{name:22s} ratios auto/None: bound {b1 / b0:.6f}, precision "
              f"{p1 / p0:.6f}, cpu {t1 / t0:.2f}")


def badly_scaled():
    S = np.diag([1.0, 1.0, 1e2, 1e2, 1e4, 1e4])
    asim, x1_0, x2_0 = case1_in_units(S)
    out = {}
    for variant, sc in (("scale=None", None), ("scale='auto'", "auto"),
                        ("scale=diag(S)", np.diag(S))):
        cert, cpu = timed(lambda: asim.certify(lam=1.0, scale=sc))
        prec = asim.precision(x1_0, x2_0, 3.5, 3.1, certificate=cert)
        out[variant] = (cert.bound, prec, cpu)
        row("case1 badly scaled", variant, asim, cert, cpu, prec)
    b0, p0, t0 = out["scale=None"]
    for variant, (b, p, t) in out.items():
        print(f"{'case1 badly scaled':22s} {variant:18s} / None: bound "
              f"{b / b0:.6f}, precision {p / p0:.6f}, cpu {t / t0:.2f}")


def arm_run(asim, arm, cert):
    times = np.arange(0.0, arm.T, 0.4)
    rng = np.random.default_rng(5)
    w = np.zeros((times.size, 4))
    # a push of 0.05 rad/s^2 in the arm's own units; in the coordinates
    # (q, q'/omega) of velocity_scale=omega it is 0.05 / omega, which is
    # the case's disturbance_bound
    w[:, 2:] = rng.choice([-1.0, 1.0], size=(times.size, 2)) * \
        arm.disturbance_bound / np.sqrt(2)
    resp = asim.simulate(arm.T, arm.x1_0, arm.x2_0, arm.ubar,
                         disturbance=(times, w), plant=arm.plant,
                         certificate=cert)
    b = resp.bound("trajectory", kappa=1.0)
    assert np.all(resp.error_norm <= b)
    return float(b.max()), float(resp.error_norm.max())


def arm(cells, auto_trajectory):
    models = (("unstructured", {}), ("structured", {"structured": True}),
              ("velocity_scale=10", {"velocity_scale": 10.0}))
    for label, kw in models:
        a = cp.cases.two_link_arm(cells=cells, **kw)
        asim = cp.ApproximateSimulation(a.concrete, a.abstraction, P=a.P,
                                        K=a.K, L=a.L)
        name = f"arm {cells}x{cells} {label}"
        base = dict(lam=a.lam, ubar_sup=a.ubar_sup, x2_sup=a.x2_sup,
                    s_procedure=False)
        variants = [("scale=None", {"scale": None})]
        if label != "velocity_scale=10":
            variants.append(("scale='auto'", {"scale": "auto"}))
            if auto_trajectory:
                def traj(c, asim=asim, a=a):
                    return arm_run(asim, a, c)[0]
                variants.append(("auto, merit=traj",
                                 {"scale": "auto", "scale_merit": traj,
                                  "scale_budget": 8}))
        out = {}
        for variant, kv in variants:
            cert, cpu = timed(lambda: asim.certify(**base, **kv))
            prec = asim.precision(a.x1_0, a.x2_0, a.ubar_sup, a.x2_sup,
                                  certificate=cert)
            tb, err = arm_run(asim, a, cert)
            out[variant] = (cert.bound, prec, tb, cpu)
            row(name, variant, asim, cert, cpu, prec,
                f"  trajectory {tb:.4g} = {tb / err:.1f}x observed {err:.4g}")
        b0, p0, tb0, t0 = out["scale=None"]
        for variant, (b, p, tb, t) in out.items():
            print(f"{name:22s} {variant:18s} / None: bound {b / b0:.6f}, "
                  f"precision {p / p0:.6f}, trajectory {tb / tb0:.6f}, cpu "
                  f"{t / t0:.2f}")


def arm_margin(cells):
    """Why "auto" gains on the structured arm: the strictness margin is
    relative to ||A'||, which the velocity factor 8 shrinks, and the
    plan-forcing gain g1 goes with the square root of the margin."""
    from ctrl_pwa.hierarchy.approx.scaling import scaled_joint
    a = cp.cases.two_link_arm(cells=cells, structured=True)
    asim = cp.ApproximateSimulation(a.concrete, a.abstraction, P=a.P,
                                    K=a.K, L=a.L)
    J = asim.joint(*asim.pairs[0])
    t = np.array([1.0, 1.0, 8.0, 8.0])
    print(f"arm {cells}x{cells} structured: ||A'|| = "
          f"{np.linalg.norm(J.A_prime, 2):.4g}, at velocities x 8 "
          f"{np.linalg.norm(scaled_joint(J, t).A_prime, 2):.4g}")
    kw = dict(lam=a.lam, ubar_sup=a.ubar_sup, x2_sup=a.x2_sup,
              s_procedure=False)
    for margin, sc in ((None, None), (None, t), (2e-8, None), (1e-9, None)):
        c = asim.certify(margin=margin, scale=sc, **kw)
        g1, g2, _ = c.gains(c.pairs[0])
        print(f"  margin {margin or 1e-7:g} scale "
              f"{None if sc is None else sc.tolist()}: bound {c.bound:.4g}"
              f" g1 {g1:.4g} g2 {g2:.6g} proven {c.prove().ok}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="paper cases at lambda = 1 instead of a search")
    ap.add_argument("--cells", type=int, default=10)
    ap.add_argument("--no-trajectory-merit", action="store_true",
                    help="skip scale='auto' with the trajectory bound as "
                    "merit (one simulation per candidate)")
    ap.add_argument("--only", choices=("paper", "badly", "arm"))
    args = ap.parse_args()
    if args.only in (None, "paper"):
        paper(args.quick)
    if args.only in (None, "badly"):
        badly_scaled()
    if args.only in (None, "arm"):
        arm(args.cells, not args.no_trajectory_merit)
        arm_margin(args.cells)


if __name__ == "__main__":
    main()
