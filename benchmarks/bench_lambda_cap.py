"""Benchmark: where the certificate's decay rate lambda is capped, on both
paper cases (the measurement behind the "decay rate" entries of
docs/limitations.md and docs/theory/tightness.md).

Not a test.  Run with ``python benchmarks/bench_lambda_cap.py`` from the
repository root (a few seconds).

For each case it prints

- the abstraction's cap: (L3) with M_2 > 0 needs
  ``lambda < 2 decay(F_j + G_j L_j)`` (smallest over the modes);
- the concrete loops' cap: the largest lambda for which ONE quadratic
  Lyapunov function ``x' X x`` (X >= I) of the concrete closed loops
  ``A_i + B_i K_i`` alone satisfies ``A' X + X A + lambda X <= 0`` for every
  distinct loop (bisection, 14 steps on [0, 20], Clarabel), and the same
  for each loop on its own (``2 decay(A_i + B_i K_i)``, attained).

Without the S-procedure's cell terms, the x-tilde block of a certificate
with one common M (its restriction to x_2 = 0) is such a function, so
lambda is below both caps.  With the cell terms this is not a proof, only
a measurement; the lambda search ends below it (about 2.06 in Case 2).
"""

import sys

import cvxpy as cvx
import numpy as np

sys.path.insert(0, ".")
import ctrl_pwa as cp  # noqa: E402


def feasible(lam, loops):
    n = loops[0].shape[0]
    X = cvx.Variable((n, n), symmetric=True)
    cons = [X >> np.eye(n)] + [A.T @ X + X @ A + lam * X << -1e-6 * np.eye(n)
                               for A in loops]
    prob = cvx.Problem(cvx.Minimize(cvx.trace(X)), cons)
    try:
        prob.solve(solver="CLARABEL")
    except cvx.error.SolverError:
        return False
    return prob.status == "optimal"


def largest(loops, hi=20.0, steps=14):
    lo = 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid, loops) else (lo, mid)
    return lo


def main():
    print(f"ctrl_pwa from {cp.__file__}")
    for name in ("case1", "case2"):
        case = getattr(cp.cases, name)()
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        con, ab = case.concrete, asim.abstraction_modes
        loops = []
        for i in range(len(con.As)):
            A = np.asarray(con.As[i]) + np.asarray(con.Bs[i]) @ asim.K[i]
            if not any(np.allclose(A, B) for B in loops):
                loops.append(A)
        cap_abs = min(-2.0 * max(np.linalg.eigvals(
            np.asarray(ab.As[j]) + np.asarray(ab.Bs[j]) @ asim.L[j]).real)
            for j in range(len(ab.As)))
        each = [largest([A]) for A in loops]
        common = largest(loops)
        print(f"{name}: abstraction cap lambda < {cap_abs:.3f}; "
              f"{len(loops)} distinct concrete loops, each alone up to "
              f"{[round(v, 2) for v in each]}, one common quadratic "
              f"function up to {common:.3f}; binding: "
              f"{'concrete loops' if common < cap_abs else 'abstraction'}")


if __name__ == "__main__":
    main()
