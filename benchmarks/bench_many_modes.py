"""Simulation cost with many modes: `PWASystem.simulate` against a bare
`solve_ivp` event loop that is given the neighbours (issue 10 item 3).

A partition of R^2 into ``--modes`` parallel strips b_k <= x0 <= b_{k+1}
(width 0.01), mode k: x' = A x + c_k with A = diag(-0.1, -1) and
c_k = (2 + 0.5 sin k, cos k), so x0' > 0 everywhere on [0, 10] and the
run crosses several hundred boundaries.  The baseline is what a user
would write without ctrl_pwa: one `solve_ivp` call per strip with two
terminal events (the strip's two facets) and the next strip taken from
the known neighbour.  Both use rtol 1e-8, atol 1e-10; best of
``--repeat`` wall times, alternating, and the two final states are
compared.

    python benchmarks/bench_many_modes.py [--modes 1000] [--repeat 3]
"""

import argparse
import time

import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

# the checkout's ctrl_pwa and tests/strip_partition.py
_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, _ROOT)
sys.path.insert(0, os.path.join(_ROOT, "tests"))

from strip_partition import A_DIAG, strips  # noqa: E402

RTOL, ATOL = 1e-8, 1e-10


def build(nmodes):
    """The strips of tests/strip_partition.py (shared with the tests that
    check the engine against the closed-form solution on them)."""
    sys_, cs, b = strips(nmodes)
    return sys_, np.diag(A_DIAG), cs, b


def bare_loop(A, cs, b, T, x0, k0):
    t, x, k, switches = 0.0, np.asarray(x0, float), k0, 0
    while t < T:
        c = cs[k]

        def f(t, x, c=c):
            return A @ x + c
        events = []
        for edge, direction in ((b[k], -1.0), (b[k + 1], 1.0)):
            if np.isfinite(edge):
                def ev(t, x, edge=edge):
                    return x[0] - edge
                ev.terminal, ev.direction = True, direction
                events.append((ev, direction))
        sol = solve_ivp(f, (t, T), x, events=[e for e, _ in events],
                        rtol=RTOL, atol=ATOL)
        t, x = float(sol.t[-1]), sol.y[:, -1]
        if sol.status != 1:
            break
        fired = [d for (e, d), te in zip(events, sol.t_events) if len(te)]
        k = k + 1 if fired[0] > 0 else k - 1       # the known neighbour
        switches += 1
    return x, switches


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--modes", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--T", type=float, default=4.0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    pwa, A, cs, b = build(args.modes)
    t_build = time.perf_counter() - t0
    x0 = np.array([0.005, 0.0])
    k0 = pwa.mode(x0)
    best_lib = best_bare = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        resp = pwa.simulate(args.T, x0, rtol=RTOL, atol=ATOL)
        best_lib = min(best_lib, time.perf_counter() - t0)
        t0 = time.perf_counter()
        x_bare, n_bare = bare_loop(A, cs, b, args.T, x0, k0)
        best_bare = min(best_bare, time.perf_counter() - t0)
    x_lib = resp.states[:, -1]
    print(f"{args.modes} modes: PWASystem built in {t_build:.2f} s "
          f"(adjacency included)")
    print(f"switches: ctrl_pwa {len(resp.switches)}, bare loop {n_bare}; "
          f"status {resp.status}")
    print(f"final states agree to {np.max(np.abs(x_lib - x_bare)):.2e}")
    print(f"PWASystem.simulate {best_lib:.3f} s, bare solve_ivp loop with "
          f"neighbours {best_bare:.3f} s: ratio {best_lib / best_bare:.2f}")
    print(f"per switch: {1e3 * best_lib / max(1, len(resp.switches)):.3f} ms "
          f"against {1e3 * best_bare / max(1, n_bare):.3f} ms")


if __name__ == "__main__":
    main()
