"""Benchmark: the reach bound against the trajectory bounds and the
falsified worst case, on both paper cases, in one run.

Not a test.  Run with ``python benchmarks/bench_reach.py`` from the
repository root (``--runs N`` random disturbances per case, default 200;
``--T`` the plan length, default 12 s; ``--lam`` a fixed certificate lambda,
default the lambda search).

For both cases (``ctrl_pwa.cases.case1()``, ``case2()``, their x1_0, x2_0
and ubar) it prints, against the falsified worst case (``asim.falsify``,
adjoint search, 8 starts, 4 iterations, seed 0):

- the trajectory bound (common lambda) along the worst run, and its cost
  (one ``simulate``);
- the trajectory bound with per-pair rates (``cp.pair_decay_rates`` and
  ``simulate(..., decay=...)``), and its cost (the rate SDPs plus one
  ``simulate``); both are integrated along the worst run's own pairs, so
  they bound that run only;
- the same two comparison bounds from t = 0 over the pairs the tube and
  the window covers found reachable (the ``"trajectory_t0"`` cover of the
  reach bound, Lemma R8), which bound every admissible run;
- the reach bound (``asim.reach_bound``), sound or not, its windows and
  which cover was used in each, and its cost split into the nominal run,
  the tube and the windows;
- the largest error under ``--runs`` random admissible disturbances
  (piecewise constant, bang-bang and state dependent, seeded) and whether
  the reach bound held at every sample of every run;
- the reach bound with the polytope cover too (``covers=cp.COVERS``, Lemma
  R9): its factor, whether it is sound, how long the polytope cover lasted
  in each window and what it cost, and whether it held on every run;
- the falsification seeded from the reach bound (``falsify(...,
  seed_from=rb)``, same starts and iterations) against the unseeded one.
"""

import argparse
import sys
import time

import numpy as np

sys.path.insert(0, ".")
import ctrl_pwa as cp  # noqa: E402


def _random(rng, n, cbar, T, count):
    out = []
    for k in range(count):
        tp = np.linspace(0.0, T, 13)[:-1]
        if k % 3 == 0:
            v = rng.standard_normal((tp.size, n))
            out.append((tp, cbar * v / np.linalg.norm(v, axis=1,
                                                       keepdims=True)))
        elif k % 3 == 1:
            out.append((tp, cbar * rng.choice([-1.0, 1.0], size=(
                tp.size, n)) / np.sqrt(n)))
        else:
            d = rng.standard_normal(n)
            d /= np.linalg.norm(d)
            s = float(rng.choice([-1.0, 1.0]))
            out.append(lambda t, x, d=d, s=s: s * cbar * d * np.sign(
                np.sin(3.0 * t + x[0]) + 0.1))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--T", type=float, default=12.0)
    ap.add_argument("--lam", type=float, default=None)
    ap.add_argument("--cases", default="case1,case2")
    args = ap.parse_args()
    print(f"ctrl_pwa from {cp.__file__}")
    for name in args.cases.split(","):
        case = getattr(cp.cases, name)()
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        t = time.perf_counter()
        cert = asim.certify(lam=args.lam)
        t_cert = time.perf_counter() - t
        T = args.T
        t = time.perf_counter()
        fal = asim.falsify(T, case.x1_0, case.x2_0, case.ubar, n_starts=8,
                           max_iter=4, seed=0)
        t_fal = time.perf_counter() - t
        worst = fal.max_error
        wr = fal.response
        t = time.perf_counter()
        r = asim.simulate(fal.grid, case.x1_0, case.x2_0, case.ubar,
                          disturbance=fal.disturbance)
        t_traj = time.perf_counter() - t
        traj = float(np.max(r.bound("trajectory")))
        t = time.perf_counter()
        dec = cp.pair_decay_rates(cert)
        t_dec = time.perf_counter() - t
        t = time.perf_counter()
        rp = asim.simulate(fal.grid, case.x1_0, case.x2_0, case.ubar,
                           disturbance=fal.disturbance, decay=dec)
        t_pair = time.perf_counter() - t
        pair = float(np.max(rp.bound("trajectory")))
        t = time.perf_counter()
        rb = asim.reach_bound(T, case.x1_0, case.x2_0, case.ubar, decay=dec)
        t_reach = time.perf_counter() - t
        t = time.perf_counter()
        rbc = asim.reach_bound(T, case.x1_0, case.x2_0, case.ubar)
        t_rbc = time.perf_counter() - t
        t = time.perf_counter()
        rbp = asim.reach_bound(T, case.x1_0, case.x2_0, case.ubar, decay=dec,
                               covers=cp.COVERS)
        t_rbp = time.perf_counter() - t
        reach = rb.max_bound
        tube = rb.covers["tube"]
        held_fal = bool(np.all(wr.error_norm <= rb.at(wr.time)))
        print(f"\n== {name}: T = {T:g} s, lambda = {cert.lam:.4g} "
              f"(certify {t_cert:.1f} s), falsified worst max ||e|| = "
              f"{worst:.4f} ({fal.n_simulations} sims, {t_fal:.1f} s)")
        print(f"  trajectory bound       {traj:8.4f}  x{traj / worst:6.3f}  "
              f"cost {t_traj:.2f} s (one simulate)")
        print(f"  per-pair trajectory    {pair:8.4f}  x{pair / worst:6.3f}  "
              f"cost {t_dec:.2f} s rates + {t_pair:.2f} s simulate")
        for lab, r_, tt in (("common lambda", rbc, t_rbc),
                            ("per-pair rates", rb, t_reach)):
            v = float(np.nanmax(r_.covers["trajectory_t0"]))
            print(f"  sound from-t0 trajectory over the reachable pairs, "
                  f"{lab}: {v:8.4f}  x{v / worst:6.3f} (reach bound with "
                  f"it: {r_.max_bound:.4f}, {tt:.2f} s)")
        print(f"  reach bound            {reach:8.4f}  x{reach / worst:6.3f}  "
              f"cost {t_reach:.2f} s (nominal run "
              f"{rb.cost['nominal_run']:.2f} s, tube {rb.cost['tube']:.2f} "
              f"s, windows {rb.cost['windows']:.2f} s); sound everywhere: "
              f"{rb.sound_everywhere}; holds on the falsified run: "
              f"{held_fal}")
        pc = rbp.covers["polytope"]
        kp = np.flatnonzero(np.isfinite(pc))
        won = int(np.sum(rbp.step_cover == "polytope"))
        held_p = bool(np.all(wr.error_norm <= rbp.at(wr.time)))
        print(f"  with the polytope cover {rbp.max_bound:8.4f}  "
              f"x{rbp.max_bound / worst:6.3f}  cost {t_rbp:.2f} s (polytope "
              f"cover {rbp.cost['polytope']:.2f} s); sound everywhere: "
              f"{rbp.sound_everywhere}; holds on the falsified run: {held_p}; "
              + (f"polytope cover on {kp.size} steps, t in "
                 f"[{rbp.time[kp[0]]:.3f}, {rbp.time[kp[-1] + 1]:.3f}], "
                 f"from {pc[kp[0]]:.4f} to "
                 f"{pc[kp[-1]]:.4f}, smallest sound cover on {won} steps"
                 if kp.size else "polytope cover not used (no window)"))
        for w in rbp.windows:
            print("    polytope run, covers by step: " + ", ".join(
                f"[{a:.3f}, {b:.3f}] {c}" for a, b, c in w.segments))
        if np.any(np.isfinite(tube)):
            ok = np.isfinite(tube)
            print(f"  exact tube (outside windows) max {np.max(tube[ok]):.4f} "
                  f"over t < {rb.time[:-1][ok].max():.3f}; falsified max "
                  f"there {np.max(wr.error_norm[wr.time <= rb.time[:-1][ok].max()]):.4f}")
        t = time.perf_counter()
        fs = asim.falsify(T, case.x1_0, case.x2_0, case.ubar, n_starts=8,
                          max_iter=4, seed_from=rb)
        t_fs = time.perf_counter() - t
        tf = fs.response.time
        print(f"  falsify seeded from rb  {fs.max_error:8.4f} against "
              f"{worst:.4f} unseeded ({fs.n_simulations} sims, {t_fs:.1f} s;"
              f" relative difference {fs.max_error / worst - 1:+.2e}); "
              f"reach / seeded worst x{reach / fs.max_error:6.3f}; the "
              f"bound held on the seeded run: "
              f"{bool(np.all(fs.response.error_norm <= rb.at(tf)))}")
        for w in rb.windows:
            mb = ", ".join(f"{k} {v:.4f}" for k, v in w.max_bound.items()
                           if np.isfinite(v))
            print(f"  window [{w.t0:.3f}, {w.t1:.3f}] pairs {list(w.pairs)} "
                  f"cover {w.cover} (max: {mb}) {w.reason}")
            print("    covers by step: " + ", ".join(
                f"[{a:.3f}, {b:.3f}] {c}" for a, b, c in w.segments))
        if args.runs:
            rng = np.random.default_rng(2022)
            n = case.concrete.nstates
            cbar = float(np.min(case.concrete.disturbance_bound))
            t = time.perf_counter()
            emax, held = 0.0, True
            for w in _random(rng, n, cbar, T, args.runs):
                kw = dict(input_hold="zoh") if isinstance(w, tuple) else {}
                rr = asim.simulate(rb.time, case.x1_0, case.x2_0, case.ubar,
                                   disturbance=w, **kw)
                held &= bool(np.all(rr.error_norm <= rb.at(rr.time)))
                held_p &= bool(np.all(rr.error_norm <= rbp.at(rr.time)))
                emax = max(emax, float(rr.error_norm.max()))
            print(f"  {args.runs} random disturbances: max ||e|| {emax:.4f}, "
                  f"reach bound held at every sample: {held} (with the "
                  f"polytope cover: {held_p}) "
                  f"({time.perf_counter() - t:.1f} s)")


if __name__ == "__main__":
    main()
