"""Benchmark: PWA systems with many modes, from construction to certificate
to simulation (issue 10).

Not a test.  Run from the repository root::

    python benchmarks/bench_scale.py                      # every size
    python benchmarks/bench_scale.py --sizes 10x6,50x8 --monolithic-timeout 120
    python benchmarks/bench_scale.py --sizes 200x12 --profile
    python benchmarks/bench_scale.py --family [--size 1000x20] [--seeds 0,1]

Random matched PWA systems (a common P by construction, modes perturbed
around one base mode, LQR gains, a linear abstraction of dimension 2,
``disturbance_bound=0.1``, ``lam=0.1``) on two layouts:

* ``strips``: the modes on parallel strips of x_0;
* ``grid``: a grid of boxes in the first 2 coordinates (3 for 1000 modes).

For each (modes, n) it prints the wall time of every stage and the peak
RSS of the process that ran them (one child process per size, so the
peaks do not mix):

* ``construct``: ``PWASystem(modes, regions)`` (empty/overlap checks);
* ``pairs``: ``ApproximateSimulation(concrete, abstraction, P=P)``
  (admissible pairs, matching with P given, LQR gains, joint systems);
* ``certify``: ``certify(joints, lam, method="constraint_generation")``;
* ``verify``: ``Certificate.verify()`` on every pair;
* ``simulate``: ``ApproximateSimulation.simulate`` over a run whose x_1
  sweeps across the strips, with the number of switches.

and, computed in the same run wherever they finish within
``--monolithic-timeout`` seconds (each in a child process that is killed at
the limit), three monolithic baselines, all pairs in one problem (every
pair's (L1), (L3) and objective terms):

* ``mono-clarabel``: the formulation of the constraint-generation master
  as numpy-built sparse data passed to Clarabel directly
  (``master="clarabel"``), the fastest way we found to hand the whole
  problem to an off-the-shelf solver;
* ``mono-ipm``: the same problem solved by ``ctrl_pwa.certification.block_sdp``, the
  interior-point method of the default master (``master="ipm"``): it shows
  how much of the speed-up comes from the solver and how much from
  constraint generation;
* ``mono-cvxpy``: the library's monolithic ``certify(method="monolithic",
  backend="cvxpy")`` (cvxpy + Clarabel, all pairs lifted), what a user
  would write with cvxpy.

The ratios are baseline time / constraint-generation time, and
``obj diff`` is how far the constraint-generation objective is from the
baseline's (relative; negative means constraint generation is lower).

``--family`` (issue 23, item 2) runs, one child process per instance,
the family of tests/family_modes.py (strips along a random direction,
grids in a random plane and hyperplane arrangements, each at three
condition numbers of the base A, feasible by construction, P solved),
the two generators of bench_matching.py and the two-link arm of
`pwa_from_nonlinear`, and prints per instance the CPU seconds of
construction, certify (constraint generation) and the proof, the rounds,
the Clarabel fallbacks the loop counted, and the iterations and status of
every block_sdp master.

``--huge`` (issue 23, item 3) runs the 10,000-mode instances of
benchmarks/bench_huge.py (the two-link arm on a 100x100 grid, 10,000
strips in R^8), one child process each, and prints the CPU seconds of
every stage, the peak RSS, the simulation against every bound and, for
the strips, the common-Lyapunov check of the instance.

OpenBLAS threads are pinned to 1 (``OPENBLAS_NUM_THREADS=1``) unless set:
on a shared 2-core machine multithreaded BLAS made every small LQR solve
~10x slower.
"""

import argparse
import json
import os
import subprocess
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
# use the ctrl_pwa of the checkout this script lives in
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__))), "tests"))   # matched_modes.py, checks.py
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from checks import certify_objective  # noqa: E402  (tests/checks.py)

SIZES = "10x6,50x8,200x12,1000x20"
BASELINES = ("mono-clarabel", "mono-ipm", "mono-cvxpy")
LAM = 0.1


# -- the random matched systems ------------------------------------------------
def _factor(nmodes, d):
    """Grid sizes g_1 x ... x g_d = nmodes, as equal as possible."""
    sizes, rest = [], nmodes
    for k in range(d, 0, -1):
        target = rest ** (1.0 / k)
        best = min((s for s in range(1, rest + 1) if rest % s == 0),
                   key=lambda s: abs(s - target))
        sizes.append(best)
        rest //= best
    return sizes


def _cuts(g, width):
    return np.linspace(-width, width, g + 1)[1:-1]


def regions(nmodes, n, layout, width=3.0):
    import ctrl_pwa as cp
    d = 1 if layout == "strips" else (3 if nmodes >= 1000 else 2)
    sizes = [nmodes] if d == 1 else _factor(nmodes, d)
    ts = [_cuts(g, width) for g in sizes]
    out = []
    for idx in np.ndindex(*sizes):
        E, f = [], []
        for c, (k, g) in enumerate(zip(idx, sizes)):
            if k > 0:
                E.append(np.eye(n)[c]), f.append(ts[c][k - 1])
            if k < g - 1:
                E.append(-np.eye(n)[c]), f.append(-ts[c][k])
        out.append(cp.Polyhedron(np.array(E).reshape(-1, n), np.array(f),
                                 dim=n))
    return out


def random_matched(nmodes, n, layout, seed=0, spread=0.1):
    """Modes A_i = A_0 + noise, B_i = B_0 scaled, corrected so that
    A_i P + B_i Q_i = P F and C_i P = I with one P (decision D3; the
    generator of tests/matched_modes.py), on the given layout."""
    import control as ct
    from matched_modes import matched_modes
    m = 2
    modes, P, F = matched_modes(nmodes, n, seed, spread, m)
    return modes, regions(nmodes, n, layout), \
        ct.ss(F, np.eye(m), np.eye(m), 0), P


def _rss_mb():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# -- child processes -------------------------------------------------------------
def _build(nmodes, n, layout):
    import ctrl_pwa as cp
    modes, regs, absys, P = random_matched(nmodes, n, layout)
    t0 = time.perf_counter()
    con = cp.PWASystem(modes, regs, disturbance_bound=0.1)
    t1 = time.perf_counter()
    asim = cp.ApproximateSimulation(con, absys, P=P)
    t2 = time.perf_counter()
    return con, asim, t1 - t0, t2 - t1


def child_pipeline(nmodes, n, layout, simulate, profile):
    import ctrl_pwa as cp
    from ctrl_pwa.certification.constraint_generation import certify_constraint_generation
    con, asim, t_con, t_pairs = _build(nmodes, n, layout)
    joints = [asim.joint(*p) for p in asim.pairs]
    prof = None
    if profile:
        import cProfile
        prof = cProfile.Profile()
        prof.enable()
    t0 = time.perf_counter()
    cert, info = certify_constraint_generation(joints, LAM, return_info=True)
    t_cert = time.perf_counter() - t0
    if prof is not None:
        prof.disable()
        import io
        import pstats
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("cumulative").print_stats(22)
        sys.stderr.write(buf.getvalue())
    asim.certificate = cert
    t0 = time.perf_counter()
    ok = cert.verify().ok
    t_ver = time.perf_counter() - t0
    out = dict(construct=t_con, pairs=t_pairs, npairs=len(joints),
               certify=t_cert, verify=t_ver, verified=ok, bound=cert.bound,
               objective=certify_objective(cert), rounds=info["rounds"],
               working=len(info["working_set"]), form=info["form"],
               facets=len(con.adjacency.facets))
    if simulate:
        # the plan drives x_1 ~ P x_2 along x_0, across the partition and
        # back: x_2 moves along d = pinv(P) e_0, and (P d)_0 = |P[0]|
        P = asim.P
        d = np.linalg.pinv(P)[:, 0]
        d /= np.linalg.norm(d)
        x2_0 = -2.5 * d / np.linalg.norm(P[0])
        x1_0 = P @ x2_0

        def ubar(t):
            return 20.0 * d * np.cos(0.5 * t)
        t0 = time.perf_counter()
        try:
            resp = asim.simulate(12.0, x1_0, x2_0, ubar, outside="stop",
                                 max_switches=5000)
            out["switches"] = int(np.count_nonzero(
                np.diff(resp.active_pairs[:, 0]) != 0))
            out["sim_status"] = str(resp.status)
        except Exception as exc:  # noqa: BLE001 - report, do not crash
            out["sim_status"] = f"error: {type(exc).__name__}: {exc}"[:80]
        out["simulate"] = time.perf_counter() - t0
    out["rss_mb"] = _rss_mb()
    return out


def child_mono(nmodes, n, layout, which):
    import ctrl_pwa as cp
    from ctrl_pwa.certification.constraint_generation import certify_constraint_generation
    con, asim, _, _ = _build(nmodes, n, layout)
    joints = [asim.joint(*p) for p in asim.pairs]
    t0 = time.perf_counter()
    if which in ("mono-clarabel", "mono-ipm"):
        # every pair in the first working set: the monolithic problem
        cert = certify_constraint_generation(
            joints, LAM, initial=[J.pair for J in joints],
            master=which.split("-")[1])
    else:
        cert = cp.certify(joints, lam=LAM, backend="cvxpy",
                          method="monolithic")
    t = time.perf_counter() - t0
    return dict(seconds=t, bound=cert.bound, objective=certify_objective(cert),
                verified=cert.verify().ok, rss_mb=_rss_mb())


# -- the family of instances (issue 23, item 2) --------------------------------
FAMILY_SEEDS = "0,1,2,3,4"


class _MasterLog:
    """Every master of the run, in order: each `CongruenceSDP.solve` (the
    block_sdp master) as (status, iterations, seconds) the solver
    returned, and each Clarabel master the loop called (its fallback) as
    ("clarabel", 0, seconds), by wrapping the method and the loop's
    name."""

    def __init__(self):
        from ctrl_pwa.certification import block_sdp
        from ctrl_pwa.certification.constraint_generation import loop
        self.runs = []
        cls = block_sdp.CongruenceSDP
        orig = cls.solve
        orig_cl = loop.master_clarabel
        log = self

        def solve(self, c, *a, **k):
            res = orig(self, c, *a, **k)
            log.runs.append((res.status, res.iterations, res.seconds))
            return res

        def master_clarabel(*a, **k):
            out = orig_cl(*a, **k)
            log.runs.append(("clarabel", 0, out[-1]))
            return out
        cls.solve = solve
        loop.master_clarabel = master_clarabel


def family_instances(size, seeds):
    """(name, kwargs) of every instance of the family at ``size`` (modes,
    n): the three layouts of tests/family_modes.py at three condition
    numbers of the base A; the two generators of bench_matching.py
    (``issue``: the instance of issue 23, B scaled by +-20 % and a random
    Q per mode; ``skewed``: a non-orthonormal P, a base A of condition
    1e3, three inputs scaled over two decades), which are not feasible by
    construction; and the two-link arm of `pwa_from_nonlinear` (n = 4,
    cells^2 ~ modes)."""
    from family_modes import CONDS, LAYOUTS
    out = []
    for seed in seeds:
        for layout in LAYOUTS:
            for cond in CONDS:
                out.append(dict(kind="family", layout=layout, cond=cond,
                                modes=size[0], n=size[1], seed=seed))
        for gen in ("issue", "skewed"):
            out.append(dict(kind="family", layout=gen, cond=None,
                            modes=size[0], n=size[1], seed=seed))
        out.append(dict(kind="family", layout="arm", cond=None,
                        modes=size[0], n=4, seed=seed))
    return out


def child_family(args):
    """One instance of the family: construction (PWASystem and
    ApproximateSimulation, P solved), certify by constraint generation,
    the floating-point proof; CPU seconds of each, the rounds, the
    Clarabel fallbacks the loop counted (``info["fallbacks"]``) and the
    iterations of every block_sdp master."""
    import ctrl_pwa as cp
    from ctrl_pwa.certification.constraint_generation import \
        certify_constraint_generation
    from family_modes import common_lyapunov_margin, family_instance
    log = _MasterLog()
    c0 = time.process_time()
    lam, kw, margin = LAM, {}, None
    if args["layout"] == "arm":
        cells = max(2, int(round(np.sqrt(args["modes"]))))
        # the grid's sampling and bounds are seeded by the grid itself;
        # the seed moves the joint ranges by up to 0.1 rad
        rng = np.random.default_rng(args["seed"])
        lo1, lo2 = rng.uniform(-0.1, 0.1, 2)
        arm = cp.cases.two_link_arm(cells=cells,
                                    q1_range=(-1.0 + lo1, 1.0 + lo1),
                                    q2_range=(0.6 + lo2, 2.2 + lo2),
                                    samples=32)
        c1 = time.process_time()
        # the case's computed-torque gains (with LQR gains lam = 4 is
        # infeasible); P solved
        asim = cp.ApproximateSimulation(arm.concrete, arm.abstraction,
                                        K=arm.K, L=arm.L)
        lam = arm.lam
        kw = dict(ubar_sup=arm.ubar_sup, x2_sup=arm.x2_sup)
    elif args["layout"] in ("issue", "skewed"):
        from bench_matching import instance
        con, absys = instance("strips" if args["layout"] == "issue"
                              else "skewed", args["modes"], args["n"],
                              args["seed"])
        c1 = time.process_time()
        asim = cp.ApproximateSimulation(con, absys)
    else:
        con, absys, _ = family_instance(args["layout"], args["modes"],
                                        args["n"], args["seed"],
                                        args["cond"])
        c1 = time.process_time()
        asim = cp.ApproximateSimulation(con, absys)
    c2 = time.process_time()
    joints = [asim.joint(*p) for p in asim.pairs]
    cj = time.process_time()
    if args["layout"] not in ("arm", "issue", "skewed"):
        margin = common_lyapunov_margin(joints, lam)[1]
    c3 = time.process_time()
    # joints: building the joint systems (part of end to end); margin_s:
    # the diagnostic common-Lyapunov margin (not part of end to end)
    out = dict(args, pairs=len(joints), model=c1 - c0, construct=c2 - c0,
               joints=cj - c2, margin_s=c3 - cj, margin=margin, lam=lam)
    try:
        cert, info = certify_constraint_generation(joints, lam,
                                                   return_info=True, **kw)
    except Exception as exc:  # noqa: BLE001 - a row, not a crash
        out.update(certify=time.process_time() - c3, error=
                   f"{type(exc).__name__}: {exc}"[:600],
                   masters=log.runs)
        return out
    c4 = time.process_time()
    try:
        cert.prove()
        proved = True
    except Exception as exc:  # noqa: BLE001
        proved = f"{type(exc).__name__}: {exc}"[:600]
    c5 = time.process_time()
    # end to end: construction, joints, certify and prove (CPU s; the
    # margin diagnostic and the imports left out)
    out.update(certify=c4 - c3, prove=c5 - c4, proved=proved,
               end_to_end=(c2 - c0) + (cj - c2) + (c5 - c3),
               rounds=info["rounds"], fallbacks=info["fallbacks"],
               working=len(info["working_set"]), masters=log.runs,
               objective=certify_objective(cert), status=cert.status)
    return out


def print_family_row(r):
    name = (f"{r['layout']}" + (f" c{r['cond']:g}" if r["cond"] else ""))
    size = f"{r['modes']}x{r['n']}"
    head = f"{name:<16}{r['seed']:>5}{size:>9}"
    if "pairs" not in r:
        print(f"{head}  failed: {r.get('error')}")
        return
    its = ",".join("C" if s == "clarabel" else
                   f"{k}{'' if s in ('solved', 'inaccurate') else s[0]}"
                   for s, k, _ in r["masters"]) + \
        f"; {sum(sec for _, _, sec in r['masters']):.1f} s"
    if "error" in r:
        print(f"{head}{r['pairs']:>6}{r['construct']:>8.2f}"
              f"{r['certify']:>9.2f}  error: {r['error']} [{its}]",
              flush=True)
        return
    print(f"{head}{r['pairs']:>6}{r['construct']:>8.2f}{r['certify']:>9.2f}"
          f"{r['prove']:>8.2f}{r['end_to_end']:>8.2f}{r['rounds']:>7}{r['fallbacks']:>5}"
          f"{r['working']:>6}  {'yes' if r['proved'] is True else r['proved']}"
          f"  [{its}]" + (f" margin {r['margin']:.3g}"
                          if r.get("margin") is not None else ""),
          flush=True)


def run_family(size, seeds, only=None, jsonl=None):
    print(f"bench_scale --family: lam={LAM} (arm: its own), "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"{os.cpu_count()} cores; CPU seconds per stage")
    head = (f"{'instance':<16}{'seed':>5}{'size':>9}{'pairs':>6}"
            f"{'constr':>8}{'certify':>9}{'prove':>8}{'e2e':>8}{'rounds':>7}"
            f"{'fb':>5}{'work':>6}  proved  [block_sdp iterations per "
            "master; s = stalled, m = max_iter, d = diverged; C = a "
            "Clarabel master; wall s of the masters]")
    print(head)
    print("-" * len(head))
    rows = []
    for args in family_instances(size, seeds):
        if only and args["layout"] not in only:
            continue
        r, err = run_child(args, None)
        if r is None:
            r = dict(args, error=err)
        print_family_row(r)
        rows.append(r)
        if jsonl:
            with open(jsonl, "a") as fh:
                fh.write(json.dumps(r) + "\n")
    ok = [r for r in rows if "fallbacks" in r]
    # a certify that raised returns no info: count its Clarabel masters
    # from the log, or the summary reads 0 fallbacks where there were some
    fb = [r["fallbacks"] if "fallbacks" in r else
          sum(1 for s, _, _ in r.get("masters", ()) if s == "clarabel")
          for r in rows]
    print(f"{len(rows)} instances, {len(ok)} certified, "
          f"{sum(fb)} fallbacks in all (certified or not), "
          f"{sum(1 for f in fb if f)} instance(s) with one")
    # the family's layouts are feasible by construction when the
    # common-Lyapunov margin is < 0 (a sufficient condition, checked in
    # numpy); a margin >= 0 means the construction does not vouch for
    # the instance, and the generators without the check (issue, skewed,
    # arm) neither: their fallbacks are counted apart
    for label, keep in (
            ("feasible by construction (margin < 0)",
             lambda r: r.get("margin") is not None and r["margin"] < 0),
            ("not vouched for by the construction (margin >= 0)",
             lambda r: r.get("margin") is not None and r["margin"] >= 0),
            ("no construction check (issue, skewed, arm, or failed "
             "before the check)", lambda r: r.get("margin") is None)):
        sel = [(r, f) for r, f in zip(rows, fb) if keep(r)]
        if sel:
            print(f"  {label}: {len(sel)} instances, "
                  f"{sum(1 for r, _ in sel if r.get('proved') is True)} "
                  f"certified and proved, {sum(f for _, f in sel)} "
                  f"fallbacks on {sum(1 for _, f in sel if f)} of them")
    return rows


def run_child(args, timeout):
    cmd = [sys.executable, os.path.abspath(__file__), "--child",
           json.dumps(args)]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "timeout"
    if res.returncode != 0:
        return None, res.stderr.strip().splitlines()[-1][:100] \
            if res.stderr.strip() else f"exit {res.returncode}"
    if res.stderr.strip() and args.get("profile"):
        print(res.stderr)
    return json.loads(res.stdout.strip().splitlines()[-1]), None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default=SIZES,
                    help=f"comma-separated MODESxN (default {SIZES})")
    ap.add_argument("--layouts", default="strips,grid")
    ap.add_argument("--monolithic-timeout", type=float, default=600.0,
                    help="seconds before a monolithic baseline is stopped "
                         "(default 600)")
    ap.add_argument("--no-monolithic", action="store_true")
    ap.add_argument("--baselines", default=",".join(BASELINES),
                    help="comma-separated monolithic baselines to run "
                         f"(default {','.join(BASELINES)})")
    ap.add_argument("--no-simulate", action="store_true")
    ap.add_argument("--profile", action="store_true",
                    help="cProfile of the constraint-generation certify")
    ap.add_argument("--huge", action="store_true",
                    help="the 10,000-mode rows (issue 23): the two-link arm "
                         "on a 100x100 grid and 10,000 strips in R^8, "
                         "stage by stage (CPU seconds)")
    ap.add_argument("--huge-only", default=None,
                    help="with --huge: 'arm' or 'strips' only")
    ap.add_argument("--huge-dump", default=None,
                    help="with --huge: save every stage's output to "
                         "PREFIX_arm.npz / PREFIX_strips.npz (to compare "
                         "two versions of the code array by array)")
    ap.add_argument("--family", action="store_true",
                    help="the family of instances (issue 23): strips, "
                         "grids and hyperplane arrangements at three "
                         "conditionings of A, P solved, and the two-link "
                         "arm; rounds, fallbacks, master iterations, "
                         "CPU seconds per stage")
    ap.add_argument("--size", default="200x12",
                    help="with --family: MODESxN (default 200x12)")
    ap.add_argument("--seeds", default=FAMILY_SEEDS,
                    help=f"with --family: seeds (default {FAMILY_SEEDS})")
    ap.add_argument("--family-only", default=None,
                    help="with --family: comma-separated layouts "
                         "(strips, grid, arrangement, arm)")
    ap.add_argument("--json", default=None,
                    help="with --family: append each row to this file "
                         "(one JSON object a line, as it finishes)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child is not None:
        args = json.loads(a.child)
        if args["kind"] == "family":
            out = child_family(args)
        elif args["kind"] == "huge":
            from bench_huge import child_huge
            out = child_huge(args["which"], args.get("profile"),
                             args.get("dump"))
        elif args["kind"] == "pipeline":
            out = child_pipeline(args["modes"], args["n"], args["layout"],
                                 args["simulate"], args.get("profile"))
        else:
            out = child_mono(args["modes"], args["n"], args["layout"],
                             args["kind"])
        print(json.dumps(out))
        return
    if a.family:
        size = tuple(int(v) for v in a.size.lower().split("x"))
        seeds = [int(v) for v in a.seeds.split(",") if v]
        run_family(size, seeds, a.family_only and a.family_only.split(","),
                   a.json)
        return
    if a.huge:
        from bench_huge import print_huge
        print(f"bench_scale --huge: OPENBLAS_NUM_THREADS="
              f"{os.environ.get('OPENBLAS_NUM_THREADS')}, "
              f"{os.cpu_count()} cores; stages in CPU seconds (nested: "
              "asim holds pairs, matching, gains, joints; certify holds "
              "prove)")
        for which in ("arm", "strips"):
            if a.huge_only and which != a.huge_only:
                continue
            r, err = run_child(dict(kind="huge", which=which,
                                    profile=a.profile,
                                    dump=a.huge_dump and
                                    f"{a.huge_dump}_{which}.npz"), None)
            if r is None:
                print(f"{which}: failed: {err}")
                continue
            print_huge(r)
        return
    sizes = [tuple(int(v) for v in s.lower().split("x"))
             for s in a.sizes.split(",") if s]
    layouts = [s for s in a.layouts.split(",") if s]
    print(f"bench_scale: lam={LAM}, OPENBLAS_NUM_THREADS="
          f"{os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"monolithic timeout {a.monolithic_timeout:g} s, "
          f"{os.cpu_count()} cores")
    head = (f"{'layout':<7}{'modes x n':>10}{'pairs':>6}{'constr':>8}"
            f"{'pairs s':>8}{'certify':>9}{'rounds':>7}{'work':>6}"
            f"{'verify':>8}{'sim':>7}{'sw':>5}{'RSS MB':>8}"
            + "".join(f"{b:>11}{'ratio':>7}{'obj diff':>10}"
                      for b in BASELINES))
    print(head)
    print("-" * len(head))
    for layout in layouts:
        for nm, n in sizes:
            r, err = run_child(dict(kind="pipeline", modes=nm, n=n,
                                    layout=layout,
                                    simulate=not a.no_simulate,
                                    profile=a.profile), None)
            if r is None:
                print(f"{layout:<7}{f'{nm}x{n}':>10}  failed: {err}")
                continue
            cols = [f"{layout:<7}{f'{nm}x{n}':>10}{r['npairs']:>6}"
                    f"{r['construct']:>8.2f}{r['pairs']:>8.2f}"
                    f"{r['certify']:>9.2f}{r['rounds']:>7}{r['working']:>6}"
                    f"{r['verify']:>8.2f}"
                    + (f"{r['simulate']:>7.2f}{r.get('switches', -1):>5}"
                       if 'simulate' in r else f"{'-':>7}{'-':>5}")
                    + f"{r['rss_mb']:>8.0f}"]
            for which in BASELINES:
                if a.no_monolithic or which not in a.baselines.split(","):
                    cols.append(f"{'-':>11}{'-':>7}{'-':>10}")
                    continue
                b, err = run_child(dict(kind=which, modes=nm, n=n,
                                        layout=layout),
                                   a.monolithic_timeout)
                w = 11
                if b is None:
                    tag = ">" + f"{a.monolithic_timeout:g}" \
                        if err == "timeout" else "fail"
                    cols.append(f"{tag:>{w}}{'-':>7}{'-':>10}")
                    continue
                diff = (r["objective"] - b["objective"]) / b["objective"]
                cols.append(f"{b['seconds']:>{w}.2f}"
                            f"{b['seconds'] / r['certify']:>7.1f}"
                            f"{diff:>10.1e}")
            print("".join(cols), flush=True)
            if not r["verified"]:
                print("  (certificate did not verify!)")
            if "sim_status" in r and r["sim_status"] not in (
                    "completed", "max_switches"):
                print(f"  simulate: {r['sim_status']}")
    print("Times in seconds (wall), peak RSS of the pipeline's process. "
          "The machine may be shared: compare ratios, not absolute times.")


if __name__ == "__main__":
    main()
