"""Reproduce the two simulation cases of the paper (Section IV).

Usage::

    python examples/reproduce_paper.py --out figures

For each case it builds the system with the paper's parameters, certifies
the simulation function (LMIs through picos, re-verified in numpy),
simulates the hierarchical closed loop under the paper's disturbance and
writes nine figures: ``pwa_sliding.png`` (a PWA trajectory with Filippov
sliding) and four per case:

* ``caseN_outputs.png``: the partition with both outputs, start and target
  discs (paper Figs. 2 and 5);
* ``caseN_simulation_function.png``: ||e|| and the simulation function with
  the paper's kappa (Figs. 3 and 6);
* ``caseN_bound.png``: the paper's bound and ours on the same axes
  (Figs. 4 and 7);
* ``caseN_planned.png``: a planned run with a guarantee
  (`ApproximateSimulation.plan`): the task drawn like Figs. 2 and 5 with
  the target shrunk and the obstacles grown by the certified margin, and
  the concrete output under the paper's disturbance.

It ends with a table of lambda, the bounds, max ||e|| and their ratios,
and the planned runs with their guarantees and checks,
and the tightness of the trajectory bound against the worst disturbance
found by `ApproximateSimulation.falsify` (a bounded adjoint search).
"""

import argparse
import os
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.present.plotting import place_legend  # noqa: E402


def run_case(case, out, lam=None):
    """Certify, simulate and plot one paper case; return a summary row."""
    t0 = time.perf_counter()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    t_setup = time.perf_counter() - t0
    # Signal sizes that weight the LMI objective (the bound of D9): the
    # plan is known in advance, and x_2 follows the planned path.
    ts = np.linspace(0.0, case.T, 2001)
    ubar_sup = max(float(np.linalg.norm(case.ubar(t))) for t in ts)
    x2_sup = max(float(np.linalg.norm(case.x2_0)),
                 float(np.linalg.norm(case.target[0])) + case.target[1])
    t0 = time.perf_counter()
    cert = asim.certify(lam=lam, ubar_sup=ubar_sup, x2_sup=x2_sup)
    t_cert = time.perf_counter() - t0
    report = cert.verify()
    t0 = time.perf_counter()
    resp = asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                         disturbance=case.disturbance)
    t_sim = time.perf_counter() - t0
    # Tightness against the worst disturbance found (a bounded budget: the
    # adjoint search from the largest undisturbed error, one iteration: in
    # both cases the value no longer changes after it).
    t0 = time.perf_counter()
    fal = asim.falsify(case.T, case.x1_0, case.x2_0, case.ubar, n_starts=1,
                       max_iter=1, seed=0, kappa=case.kappa)
    t_fal = time.perf_counter() - t0

    name = case.name
    fig, ax = plt.subplots(figsize=(7, 5))
    cp.plot_outputs(resp, ax=ax, bounds=case.bounds, start=case.start,
                    target=case.target)
    ax.set_title(f"{name}: outputs of the concrete system and abstraction")
    fig.tight_layout()
    # bbox_inches="tight": a legend that found no free place inside the
    # axes sits outside them (ctrl_pwa.present.plotting.place_legend)
    fig.savefig(os.path.join(out, f"{name}_outputs.png"), dpi=120,
                bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    cp.plot_simulation_function(resp, kappa=case.kappa, ax=ax)
    ax.set_title(f"{name}: output error and simulation function "
                 f"(kappa = {case.kappa:g})")
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"{name}_simulation_function.png"),
                dpi=120, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 4))
    cp.plot_bounds(resp, kappa=case.kappa, ax=ax)
    ax.set_title(f"{name}: error bounds, paper's and ours")
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"{name}_bound.png"), dpi=120,
                bbox_inches="tight")
    plt.close(fig)

    emax = float(np.max(resp.error_norm))
    bounds = {kind: float(np.max(resp.bound(kind, kappa=case.kappa)))
              for kind in ("trajectory", "corrected", "paper")}
    holds = {kind: bool(np.all(resp.error_norm
                               <= resp.bound(kind, kappa=case.kappa)))
             for kind in bounds}
    nsw = sum(1 for s in resp.switches if s.kind == "crossing")
    holds["falsified"] = all(fal.holds.values())
    return dict(case=name, lam=cert.lam, emax=emax, bounds=bounds,
                worst=fal.max_error, worst_traj=fal.max_bound["trajectory"],
                t_fal=t_fal, n_fal=fal.n_simulations,
                holds=holds, t_setup=t_setup, t_cert=t_cert, t_sim=t_sim,
                verified=report.ok, switches=nsw,
                sliding=len(resp.sliding_intervals), status=resp.status,
                pairs=asim.pairs, asim=asim)


# Planned tasks (guaranteed planning, docs: "Planning with a guarantee").
# Case 1 adds one obstacle in the middle region and the sector the paper's
# partition leaves uncovered (p2 <= -|p1|; y_1 must not enter it either).
PLAN_TASKS = {
    "case1": dict(obstacles=[((0.0, 1.5), 0.4),
                             cp.Polyhedron([[-1.0, -1.0], [1.0, -1.0]],
                                           [0.0, 0.0])],
                  fallback_radius=0.8),
    "case2": dict(obstacles=[], fallback_radius=2.5),
}


def planned_case(case, asim, out):
    """Plan the case's task with a guarantee, simulate the plan under the
    paper's disturbance and check the concrete output meets the task;
    draw it like the paper's outputs figure (target shrunk and obstacles
    grown by the margin)."""
    task = PLAN_TASKS[case.name]
    obstacles = task["obstacles"]
    centre, radius = case.target
    lines = []
    t0 = time.perf_counter()
    try:
        plan = asim.plan(case.x2_0, (centre, radius), case.T,
                         obstacles=obstacles, x1_0=case.x1_0)
    except cp.PlanningError as err:
        lines.append(f"  paper target radius {radius:g}: no guaranteed plan "
                     f"({err.reason}): {err}")
        radius = task["fallback_radius"]
        plan = asim.plan(case.x2_0, (centre, radius), case.T,
                         obstacles=obstacles, x1_0=case.x1_0)
    t_plan = time.perf_counter() - t0
    resp = asim.simulate(case.T, plan.x1_0, case.x2_0, plan.ubar,
                         disturbance=case.disturbance)
    def task_met(y1):
        """(in target at T, clear of every obstacle at every sample)."""
        in_target = float(np.linalg.norm(y1[:, -1] - centre)) <= radius
        clear = True
        for ob in obstacles:
            if isinstance(ob, cp.Polyhedron):
                # interior: every constraint strictly satisfied
                clear &= not bool(np.any(np.min(ob.slack(y1.T), axis=1) > 0))
            else:
                c, r = np.asarray(ob[0], float), float(ob[1])
                clear &= bool(np.all(np.linalg.norm(y1 - c[:, None], axis=0)
                                     > r))
        return in_target, clear

    # the task, checked on the concrete output at every sample, under the
    # paper's disturbance and under the worst one falsification finds for
    # this plan (a bounded adjoint search)
    in_target, clear = task_met(resp.y1)
    fal = asim.falsify(case.T, plan.x1_0, case.x2_0, plan.ubar, n_starts=1,
                       max_iter=1, seed=0)
    worst_target, worst_clear = task_met(fal.response.y1)
    # the paper's window, enlarged to the planned path if it leaves it
    y = np.hstack([plan.response.outputs, resp.y1])
    window = tuple((min(lo, float(v.min()) - 0.3), max(hi, float(v.max()) + 0.3))
                   for (lo, hi), v in zip(case.bounds, y))
    fig, ax = plt.subplots(figsize=(7, 5))
    plan.plot(ax=ax, response=resp, bounds=window, partition=asim.concrete)
    ax.set_title(f"{case.name}: planned run (margin {plan.kind}, "
                 f"target radius {radius:g})")
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"{case.name}_planned.png"), dpi=120,
                bbox_inches="tight")
    plt.close(fig)
    lines.append(f"  planned target radius {radius:g}, margin at T "
                 f"{plan.margin:.4f}, largest obstacle margin "
                 f"{(plan.obstacle_margin.max() if obstacles else 0):.4f}, "
                 f"{plan.iterations} rounds, {t_plan:.2f} s; corridor "
                 f"{plan.corridor}")
    lines.append(f"  guarantee: {plan.guarantee}")
    lines.append(f"  check under the paper's disturbance: y_1(T) in target "
                 f"{in_target} (|y_1(T) - centre| = "
                 f"{np.linalg.norm(resp.y1[:, -1] - centre):.4f}), clear of "
                 f"obstacles {clear}, max |e| {resp.error_norm.max():.4f}")
    lines.append(f"  check under the worst disturbance found "
                 f"(asim.falsify, {fal.n_simulations} simulations): y_1(T) "
                 f"in target {worst_target} (|y_1(T) - centre| = "
                 f"{np.linalg.norm(fal.response.y1[:, -1] - centre):.4f}), "
                 f"clear of obstacles {worst_clear}, max |e| "
                 f"{fal.max_error:.4f}")
    return dict(ok=bool(in_target and clear and worst_target and worst_clear
                        and plan.certified), lines=lines)


def pwa_figure(out):
    """A plain PWA trajectory over its partition, with a sliding motion:
    modes split at x0 = 0 with velocity (-1, 1) on the right and (1, 1) on
    the left; from (1, 0) the state reaches x0 = 0 at t = 1 and slides."""
    import control as ct
    right = cp.Polyhedron([[1.0, 0.0]], [0.0])
    left = cp.Polyhedron([[-1.0, 0.0]], [0.0])
    Z = np.zeros((2, 2))
    modes = [ct.ss(Z, np.zeros((2, 1)), np.eye(2), 0)] * 2
    sys = cp.PWASystem(modes, [right, left],
                       offsets=[[-1.0, 1.0], [1.0, 1.0]], name="sliding")
    resp = sys.simulate(5.0, [1.0, 0.0])
    fig, ax = plt.subplots(figsize=(5, 5))
    sys.plot_partition(ax=ax, bounds=((-1.5, 1.5), (-0.5, 5.5)))
    ax.plot(resp.states[0], resp.states[1], "k-", lw=2, label="x(t)")
    for t0, t1, *_ in resp.sliding_intervals:
        ax.annotate(f"sliding from t = {t0:.3f}", (0.0, 1.0), (0.2, 2.0),
                    arrowprops=dict(arrowstyle="->"))
    ax.plot(*resp.states[:, 0], "o", color="k", mfc="w", label="start")
    ax.set_title("PWA trajectory with Filippov sliding")
    place_legend(ax)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "pwa_sliding.png"), dpi=120,
                bbox_inches="tight")
    plt.close(fig)
    return resp


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="figures",
                        help="directory for the PNG figures")
    parser.add_argument("--lam", type=float, default=None,
                        help="fix lambda instead of searching it")
    parser.add_argument("--case", choices=("1", "2", "both"), default="both")
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    cases = {"1": [cp.cases.case1], "2": [cp.cases.case2],
             "both": [cp.cases.case1, cp.cases.case2]}[args.case]
    resp = pwa_figure(args.out)
    print(f"PWA example: {len(resp.switches)} switch events, sliding "
          f"intervals {[(round(a, 6), round(b, 6)) for a, b, *_ in resp.sliding_intervals]}, "
          f"final state {np.round(resp.states[:, -1], 6)}")
    rows = []
    for make in cases:
        case = make()
        row = run_case(case, args.out, lam=args.lam)
        rows.append(row)
        print(f"{case.name}: pairs {row['pairs']}, {row['switches']} "
              f"crossings, {row['sliding']} sliding intervals, status "
              f"{row['status']}, certificate verified: {row['verified']}")

    head = (f"{'case':6} {'lambda':>7} {'max|e|':>9} {'trajectory':>11} "
            f"{'corrected':>10} {'paper':>9} {'traj/e':>7} {'corr/e':>7} "
            f"{'paper/e':>8} {'worst|e|':>9} {'traj/worst':>10} "
            f"{'certify s':>9} {'sim s':>6}")
    print()
    print(head)
    print("-" * len(head))
    for r in rows:
        b, e = r["bounds"], r["emax"]
        print(f"{r['case']:6} {r['lam']:7.3f} {e:9.4f} {b['trajectory']:11.4f} "
              f"{b['corrected']:10.4f} {b['paper']:9.3f} "
              f"{b['trajectory'] / e:7.2f} {b['corrected'] / e:7.2f} "
              f"{b['paper'] / e:8.1f} {r['worst']:9.4f} "
              f"{r['worst_traj'] / r['worst']:10.2f} "
              f"{r['t_cert']:9.2f} {r['t_sim']:6.2f}")
    print()
    print("worst|e|: max ||e|| under the worst disturbance found by "
          "asim.falsify (adjoint search, ||w|| <= the stated bound); "
          "traj/worst: the trajectory bound along that run over it.")
    for r in rows:
        print(f"{r['case']}: falsification used {r['n_fal']} simulations "
              f"in {r['t_fal']:.2f} s")
    print()
    for r in rows:
        ok = all(r["holds"].values())
        print(f"{r['case']}: ||e(t)|| <= bound(t) at every sample for every "
              f"kind: {ok} {r['holds']}")
    print()
    planned = []
    for make, r in zip(cases, rows):
        case = make()
        res = planned_case(case, r["asim"], args.out)
        planned.append(res)
        print(f"{case.name}: planned run with a guarantee, task met: "
              f"{res['ok']}")
        for line in res["lines"]:
            print(line)
    print(f"figures written to {os.path.abspath(args.out)}")
    if not all(all(r["holds"].values()) and r["verified"] for r in rows):
        raise SystemExit("a bound failed or a certificate did not verify")
    if not all(p["ok"] for p in planned):
        raise SystemExit("a planned run did not meet its task")


if __name__ == "__main__":
    main()
