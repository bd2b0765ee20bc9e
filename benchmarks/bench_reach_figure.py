"""Benchmark figure: the trajectory bound, the reach bound and the
falsified worst case on one plot, for both paper cases.

Not a test.  Run with ``python benchmarks/bench_reach_figure.py`` from the
repository root (a few minutes on 2 shared cores: Case 2's lambda search
dominates); it writes ``docs/_static/reach_tightness.png``, the figure the
tightness tutorial shows (the tutorial cannot compute it within its 30 s
budget), and prints the numbers drawn.

Per case (``ctrl_pwa.cases.case1()``, ``case2()`` with their x1_0, x2_0
and the paper's plan ubar on the first ``--T`` seconds, default 12): the
lambda-searched certificate; ``asim.reach_bound`` (default grid); the
worst disturbance of ``falsify(..., seed_from=rb)`` (4 starts, 4
iterations); along that run ||e(t)|| and the trajectory bound of D9
(``bound("trajectory")``).  Case 2's reach bound has a window (shaded)
covered by the restarted trajectory bound.
"""

import argparse
import os
import sys
import time

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, ".")
import ctrl_pwa as cp  # noqa: E402

OUT = os.path.join("docs", "_static", "reach_tightness.png")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--T", type=float, default=12.0)
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    print(f"ctrl_pwa from {cp.__file__}")
    cp.set_progress(False)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    T = args.T
    for ax, name in zip(axes, ("case1", "case2")):
        case = getattr(cp.cases, name)()
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        t0 = time.perf_counter()
        cert = asim.certify()
        t_c = time.perf_counter() - t0
        t0 = time.perf_counter()
        rb = asim.reach_bound(T, case.x1_0, case.x2_0, case.ubar)
        t_r = time.perf_counter() - t0
        t0 = time.perf_counter()
        fal = asim.falsify(T, case.x1_0, case.x2_0, case.ubar, n_starts=4,
                           max_iter=4, seed_from=rb)
        t_f = time.perf_counter() - t0
        r = fal.response
        traj = r.bound("trajectory")
        held = bool(np.all(r.error_norm <= rb.at(r.time)))
        w = fal.max_error
        wins = [(round(v.t0, 2), round(v.t1, 2), v.cover) for v in rb.windows]
        print(f"{name}: lambda {cert.lam:.4g} ({t_c:.0f} s); falsified "
              f"worst {w:.4f} ({fal.n_simulations} sims, {t_f:.0f} s); "
              f"trajectory bound {traj.max():.4f} (x{traj.max() / w:.2f}); "
              f"reach bound {rb.max_bound:.4f} (x{rb.max_bound / w:.2f}, "
              f"{t_r:.1f} s, sound everywhere {rb.sound_everywhere}, "
              f"windows {wins}); "
              f"reach bound held on the worst run: {held}")
        ax.plot(r.time, traj, color="tab:orange", lw=1.4,
                label="trajectory bound (D9)")
        ax.plot(rb.time, rb.bound, color="tab:blue", lw=1.4,
                label="reach bound")
        ax.plot(r.time, r.error_norm, color="k", lw=1.0,
                label="falsified worst $\\|e\\|$")
        for v in rb.windows:
            ax.axvspan(v.t0, v.t1, color="tab:blue", alpha=0.08,
                       label=f"window ({v.cover} cover)")
        ax.set_title(f"{name}: reach x{rb.max_bound / w:.2f}, "
                     f"trajectory x{traj.max() / w:.2f} the worst case",
                     fontsize="medium")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("$\\|y_1 - y_2\\|$")
        ax.set_xlim(0, T)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize="small", loc="upper right")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
