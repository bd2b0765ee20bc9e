"""The block_sdp masters that made constraint generation fall back to
Clarabel (issue 23, item 2), before and after, in one process.

Usage::

    OPENBLAS_NUM_THREADS=1 nice -n 10 python benchmarks/bench_block_sdp_stall.py
    python benchmarks/bench_block_sdp_stall.py --skewed 0,1 --no-grid --no-pvtol

Variants: ``before`` factors the Schur complement as before
(`sdp_linalg.factor_schur`: Cholesky, else LU of the indefinite matrix)
and has no infeasibility verdict; ``after`` is the code as it is
(`block_sdp_factor.regularised_factor`, and the Farkas verdict of
`block_sdp_farkas` tried on every master that does not converge).

Instances: the grid c1 seed 17 at 200x12 of bench_scale --family (its
master stalled), the ``skewed`` generator at 200x12 (infeasible at lam =
0.1 on most seeds) and PVTOL with 6 cells (bench_small_models.py; the
lambda search's infeasible lambdas).  Per instance and variant: the
block_sdp masters (iterations; i = inaccurate, s = stalled, d =
diverged, m = max_iter, no letter = solved), their CPU, the CPU of
the Farkas checks and whether one was proven, the Clarabel masters and
their CPU, and the outcome.
"""

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))

import ctrl_pwa as cp  # noqa: E402
from ctrl_pwa.certification import block_sdp, sdp_linalg  # noqa: E402
from ctrl_pwa.certification.block_sdp_farkas import \
    FarkasVerdict  # noqa: E402
from ctrl_pwa.certification.constraint_generation import (  # noqa: E402
    certify_constraint_generation, loop, masters)

LAM = 0.1


class Probe:
    """Wraps block_sdp's solve, the Farkas check and the Clarabel master,
    recording CPU seconds; ``variant`` selects the factorisation and
    whether the verdict is tried."""

    def __init__(self):
        self.orig = (block_sdp.CongruenceSDP.solve, masters.prove_infeasible,
                     loop.master_clarabel, block_sdp.regularised_factor)
        self.reset()
        probe = self
        solve, farkas, clar, _ = self.orig

        def solve_w(sdp, c, *a, **k):
            t = time.process_time()
            res = solve(sdp, c, *a, **k)
            probe.sdp.append((res.status, res.iterations,
                              time.process_time() - t))
            return res

        def farkas_w(sdp, Xs):
            if probe.variant == "before":       # no verdict before
                return FarkasVerdict(False, "not tried", 0.0)
            t = time.process_time()
            v = farkas(sdp, Xs)
            probe.farkas.append((v.ok, time.process_time() - t))
            return v

        def clar_w(*a, **k):
            t = time.process_time()
            out = clar(*a, **k)
            probe.clarabel.append(time.process_time() - t)
            return out
        block_sdp.CongruenceSDP.solve = solve_w
        masters.prove_infeasible = farkas_w
        loop.master_clarabel = clar_w

    def reset(self):
        self.sdp, self.farkas, self.clarabel = [], [], []

    def use(self, variant):
        self.variant = variant
        block_sdp.regularised_factor = (sdp_linalg.factor_schur
                                        if variant == "before"
                                        else self.orig[3])

    def row(self, name, variant, outcome, cpu):
        tag = {"solved": "", "inaccurate": "i", "stalled": "s",
               "diverged": "d", "max_iter": "m"}
        its = ",".join(f"{k}{tag.get(s, s)}" for s, k, _ in self.sdp)
        fk = [ok for ok, _ in self.farkas]
        print(f"{name:<22}{variant:<8}{cpu:8.2f}  block_sdp [{its}] "
              f"{sum(t for *_, t in self.sdp):6.2f} s  farkas "
              f"{sum(fk)}/{len(fk)} proven {sum(t for _, t in self.farkas):5.2f}"
              f" s  clarabel {len(self.clarabel)} "
              f"{sum(self.clarabel):6.2f} s  -> {outcome}", flush=True)


def run_cg(probe, name, joints, lam):
    for variant in ("before", "after"):
        probe.use(variant)
        probe.reset()
        t = time.process_time()
        try:
            cert, info = certify_constraint_generation(joints, lam,
                                                       return_info=True)
            out = (f"certified, {info['fallbacks']} fallbacks, proved "
                   f"{cert.prove().ok}")
        except cp.PWAError as err:
            out = (f"{type(err).__name__} "
                   f"({getattr(err, 'reason', None)})")
        probe.row(name, variant, out, time.process_time() - t)


def run_search(probe, name, joints):
    for variant in ("before", "after"):
        probe.use(variant)
        probe.reset()
        t = time.process_time()
        try:
            cert = cp.certify(joints, lam=None,
                              method="constraint_generation")
            out = f"lam {cert.lam:.6g}, proved {cert.prove().ok}"
        except cp.PWAError as err:
            out = f"{type(err).__name__}"
        probe.row(name, variant, out, time.process_time() - t)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skewed", default="0,1,2,3,4",
                    help="seeds of the skewed generator at 200x12")
    ap.add_argument("--no-grid", action="store_true")
    ap.add_argument("--no-pvtol", action="store_true")
    a = ap.parse_args(argv)
    probe = Probe()
    print("bench_block_sdp_stall: CPU seconds (process_time), "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    if not a.no_grid:
        from family_modes import family_instance
        con, absys, _ = family_instance("grid", 200, 12, 17, 1.0)
        asim = cp.ApproximateSimulation(con, absys)
        run_cg(probe, "grid c1 s17 200x12",
               [asim.joint(*p) for p in asim.pairs], LAM)
    for seed in [int(s) for s in a.skewed.split(",") if s]:
        from bench_matching import instance
        con, absys = instance("skewed", 200, 12, seed)
        asim = cp.ApproximateSimulation(con, absys)
        run_cg(probe, f"skewed s{seed} 200x12",
               [asim.joint(*p) for p in asim.pairs], LAM)
    if not a.no_pvtol:
        from bench_small_models import pvtol_joints
        run_search(probe, "pvtol 6 cells search", pvtol_joints(6))


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    main()
