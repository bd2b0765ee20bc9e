"""Benchmark: certify(lam=None) on small real models (issue 21, item 6).

Not a test.  Run from the repository root::

    python benchmarks/bench_small_models.py                 # PVTOL 6, Cases 1, 2
    python benchmarks/bench_small_models.py --cells 6 8 10  # all sizes (long)
    python benchmarks/bench_small_models.py --variants new auto  # old/new default

The 12- and 24-cell models do not certify with one common M (at 12
cells the lambda search finds no feasible lambda down to its floor,
7e-7), so 10 cells is the largest size measured.

For each model, in the same process, the lambda search (`certify` with
lam=None) by

* ``old``: the path `certify` took before this benchmark was written, forced
  by its options: the monolithic LMIs (picos/cvxopt, ``method="monolithic"``,
  which is what ``"auto"`` picked below `AUTO_MIN_PAIRS` pairs until issue
  21 item 6) and the golden section without the reuse of the bisection's
  samples (``lam_search.REUSE_SAMPLES = False``);
* ``new0``: monolithic, samples reused, the golden section run out
  (``defaults["certificate.lam_search_stop_rtol"] = 0``: the search
  before the secant stop);
* ``new``: the monolithic path with today's search (samples reused, the
  golden section stopped by the secant floor, `lam_search.secant_floor`),
  the default before the switch below and the path a named backend gets;
* ``cgcold``: constraint generation with the block_sdp master
  (``method="constraint_generation"``), the golden section run out and
  every master cold-started (``masters.WARM_START = False``): that path
  before issue 21 item 6;
* ``cg0``, ``cg``: the ``new0`` and ``new`` searches by constraint
  generation, the masters warm-started across lambdas (the default of
  that path now);
* ``auto``: `certify`'s default now (``method="auto"``, no backend or
  solver named), which is ``cg`` at these sizes (issue 21 item 6).

It prints CPU seconds (``time.process_time``: the machine is shared, so
wall time is printed too but says little), the number of LMI solves (the
lambdas in ``cert.search``; a lambda re-solved by a fallback path counts
once), lambda and the proven bound.

The PVTOL model is python-control's planar vertical take-off and landing
aircraft (``examples/pvtol.py``, default parameters m = 4 kg, J = 0.0475
kg m^2, r = 0.25 m, g = 9.8 m/s^2, c = 0.05 N s/m), linearised by
`pwa_from_nonlinear` on ``cells`` strips of theta in [-0.6, 0.6] rad,
velocities within 1 m/s and 1 rad/s, thrusts within 6 N of hover, the
positions declared ``independent_of`` (f does not depend on them), sampled
error bounds.  The abstraction is a double integrator in (x, y) with the
plant's damping -c/m (so that the matching equations hold); K and L are
the default LQR gains.
"""

import argparse
import time

import control as ct
import numpy as np

import ctrl_pwa as cp
import ctrl_pwa.certification.constraint_generation.masters as masters
import ctrl_pwa.certification.lam_search as lam_search

PV = dict(m=4.0, J=0.0475, r=0.25, g=9.8, c=0.05)


def pvtol(x, u):
    """python-control's PVTOL (examples/pvtol.py), x = (x, y, theta, xdot,
    ydot, thetadot), u = (F1, F2)."""
    m, J, r, g, c = (PV[k] for k in ("m", "J", "r", "g", "c"))
    th = x[2]
    return np.array([
        x[3], x[4], x[5],
        (u[0] * np.cos(th) - u[1] * np.sin(th) - c * x[3]) / m,
        (u[0] * np.sin(th) + u[1] * np.cos(th) - m * g - c * x[4]) / m,
        r / J * u[0]])


def pvtol_joints(cells):
    m, g, c = PV["m"], PV["g"], PV["c"]
    conc = cp.pwa_from_nonlinear(
        pvtol, [np.linspace(-0.6, 0.6, cells + 1)], coords=(2,),
        u_range=([-6.0, m * g - 6.0], [6.0, m * g + 6.0]),
        x_range=([-np.inf, -np.inf, -0.6, -1.0, -1.0, -1.0],
                 [np.inf, np.inf, 0.6, 1.0, 1.0, 1.0]),
        independent_of=(0, 1), bounded=True, C=np.eye(2, 6))
    Z, I = np.zeros((2, 2)), np.eye(2)
    abst = ct.ss(np.block([[Z, I], [Z, -c / m * I]]), np.vstack([Z, I]),
                 np.hstack([I, Z]), Z)
    asim = cp.ApproximateSimulation(conc, abst)
    return [asim.joint(*p) for p in asim.pairs]


def paper_joints(name):
    case = getattr(cp.cases, name)()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    return [asim.joint(*p) for p in asim.pairs]


#: variant -> (method, REUSE_SAMPLES, lam_search_stop_rtol or None for the
#: default)
VARIANTS = {"old": ("monolithic", False, 0.0),
            "new0": ("monolithic", True, 0.0),
            "new": ("monolithic", True, None),
            "cgcold": ("constraint_generation", True, 0.0),
            "cg0": ("constraint_generation", True, 0.0),
            "cg": ("constraint_generation", True, None),
            "auto": ("auto", True, None)}


def run(label, joints, variant):
    method, reuse, stop = VARIANTS[variant]
    lam_search.REUSE_SAMPLES = reuse
    masters.WARM_START = variant != "cgcold"
    key = "certificate.lam_search_stop_rtol"
    saved = cp.defaults[key]
    if stop is not None:
        cp.defaults[key] = stop
    t0, w0 = time.process_time(), time.perf_counter()
    try:
        cert = cp.certify(joints, lam=None, method=method)
        out = (f"solves {len(cert.search):3d}  lam {cert.lam:.6g}  bound "
               f"{cert.bound:.10g}  proven {cert.prove().ok}  "
               f"{cert.backend}")
    except cp.PWAError as err:
        out = f"{type(err).__name__}: {str(err)[:120]}"
    finally:
        lam_search.REUSE_SAMPLES = True
        masters.WARM_START = True
        cp.defaults[key] = saved
    print(f"{label:14s} {variant:4s} cpu {time.process_time() - t0:7.2f} s "
          f"(wall {time.perf_counter() - w0:6.1f} s)  {out}", flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cells", type=int, nargs="*", default=[6])
    ap.add_argument("--no-cases", action="store_true")
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS),
                    choices=list(VARIANTS))
    args = ap.parse_args()
    cp.certify(paper_joints("case1"), lam=1.0)                  # imports
    cp.certify(paper_joints("case1"), lam=1.0, method="constraint_generation")
    models = [] if args.no_cases else [("case1", paper_joints("case1")),
                                       ("case2", paper_joints("case2"))]
    models += [(f"pvtol {n} cells", pvtol_joints(n)) for n in args.cells]
    for label, joints in models:
        for variant in args.variants:
            run(f"{label} ({len(joints)}p)", joints, variant)


if __name__ == "__main__":
    main()
