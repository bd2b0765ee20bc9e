"""Benchmark: ApproximateSimulation.simulate / certify on the paper cases.

Not a test.  Run with ``python benchmarks/bench_approx.py`` from the
repository root (about 40 s; ``--profile`` adds cProfile listings of
one ``simulate`` and one ``certify`` call per case, ``--repeat N`` changes
the best-of count).
Everything runs in one process and every timing is the best of
``REPEAT`` interleaved runs (``time.perf_counter``), as in
``bench_hybrid.py``.

For both paper cases (``ctrl_pwa.cases.case1()``, ``case2()``) it prints

(a) simulation: ``asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
    disturbance=case.disturbance)`` against a bare ``scipy.integrate.
    solve_ivp`` event loop that integrates the same closed-loop field of
    z = [x_1; x_2; beta] (rebuilt here from the public matrices, gains and
    certificate) with one terminal event per row of the same pair regions
    (``pair_region(...).remove_duplicate_rows()``), at the same rtol/atol,
    restarting in the first other region that contains the event point.
    Also: the bare loop on the façade's own per-pair fields
    (``asim._closed_loop``, private), and ``simulate_hybrid`` alone on
    those fields (what the engine costs without the façade).  The final
    states of all runs are compared.
(b) certification: ``asim.certify(lam=1.0)`` against the lambda search
    ``asim.certify(lam=None)``, the ratio and the number of LMI solves
    (``len(cert.search)``).
(c) post-processing: the construction of ``ApproximateSimulationResponse``
    from a finished trajectory (it evaluates S, u~_2, y_1, y_2 and the
    disturbance sample by sample) against ``simulate_hybrid`` alone, and its
    share of the whole ``simulate`` call; plus what grouping the per-sample
    loops by pair (numpy, same results) would cost, as a reference.
"""

import argparse
import cProfile
import io
import pstats
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

import ctrl_pwa as cp
from ctrl_pwa import Polyhedron
from ctrl_pwa.hierarchy.approx import ApproximateSimulationResponse
from ctrl_pwa.certification.bounds import TrajectoryBound, storage
from ctrl_pwa.simulation.hybrid import simulate_hybrid
from ctrl_pwa.relation.pairs import pair_region
from ctrl_pwa.simulation.signals import as_signal

REPEAT = 5
RTOL, ATOL = 1e-8, 1e-10
#: A point counts as inside a region when every slack is >= -this, relative
#: to 1 + ||E_k|| ||z|| (only the bare loop's switch rule uses it).
INSIDE_TOL = 1e-9


# -- timing helpers ------------------------------------------------------------
def interleaved(funcs, repeat=REPEAT):
    """Best-of-``repeat`` wall times of the callables in ``funcs`` (a dict
    name -> callable), run alternately with a rotating order; returns
    ``{name: (best_time, last_result)}``."""
    names = list(funcs)
    best = {k: np.inf for k in names}
    last = {}
    for r in range(repeat):
        order = names[r % len(names):] + names[:r % len(names)]
        for k in order:
            t0 = time.perf_counter()
            last[k] = funcs[k]()
            best[k] = min(best[k], time.perf_counter() - t0)
    return {k: (best[k], last[k]) for k in names}


def ms(t):
    return f"{t * 1e3:8.2f} ms"


# -- the bare reference --------------------------------------------------------
def closed_loop_regions(asim):
    """The pair regions in R^(n+m+1) (zero beta column), as simulate builds
    them."""
    n, m = asim.concrete.nstates, asim.P.shape[1]
    regions = []
    for p in asim.pairs:
        reg = pair_region(asim.concrete, asim.abstraction, asim.P, p,
                          switching=asim.abstraction_switching)
        reg = reg.remove_duplicate_rows()
        regions.append(Polyhedron(
            np.hstack([reg.E, np.zeros((reg.nconstraints, 1))]), reg.f,
            dim=n + m + 1))
    return regions


def bare_fields(asim, cert, ubar, dist):
    """Closed-loop fields z' = f_p(t, z), z = [x_1; x_2; beta], built from
    public pieces: paper eq. (In_ij) for the concrete input, eq.
    (abstraction_ioft) for the abstraction, the comparison bound of D9 for
    beta.  ``ubar`` is f(t), ``dist`` is f(t) (the raw case callables)."""
    n, m = asim.concrete.nstates, asim.P.shape[1]
    P = asim.P
    half_lam = 0.5 * float(cert.lam)
    sqrt_m = float(np.sqrt(cert.m_max))
    fields = []
    for (i, j) in asim.pairs:
        A, B = asim.concrete.As[i], asim.concrete.Bs[i]
        off = asim.concrete.offsets[i]
        K, L = asim.K[i], asim.L[j]
        R, Q = asim.R[(i, j)], asim.Q[(i, j)]
        if asim.is_linear:
            F = np.asarray(asim.abstraction.A, dtype=float)
            G = np.asarray(asim.abstraction.B, dtype=float)
        else:
            F, G = asim.abstraction.As[j], asim.abstraction.Bs[j]
        # u_v = K (x1 - P x2) + Q x2 + R (L x2 + ubar)   (eq. (In_ij))
        A11 = A + B @ K
        A12 = B @ (Q + R @ L - K @ P)
        B1u = B @ R
        A22 = F + G @ L
        J = asim.joint(i, j)
        Mh = cert.Mhalf((i, j))
        F1 = Mh @ np.asarray(J.B1, dtype=float)
        F2 = Mh @ np.asarray(J.B2, dtype=float)
        c = float(np.linalg.norm(Mh @ J.C_c, 2)) * float(J.c_bound)

        def field(t, z, A11=A11, A12=A12, B1u=B1u, A22=A22, G=G, off=off,
                  F1=F1, F2=F2, c=c):
            x1, x2, beta = z[:n], z[n:n + m], z[n + m]
            u = ubar(t)
            v = F1 @ x2 + F2 @ u
            return np.concatenate([
                A11 @ x1 + A12 @ x2 + B1u @ u + off + dist(t),
                A22 @ x2 + G @ u,
                [half_lam * (sqrt_m - beta) + np.sqrt(v @ v) + c]])

        fields.append(field)
    return fields


def bare_loop(fields, regions, T, z0, q0):
    """Minimal solve_ivp event loop: terminal events (direction -1) on every
    region row, the event point is the last sample, the next mode is the
    first other region containing it.  Returns (t, z, switch_times,
    segments, rhs_evaluations)."""
    def make_events(reg):
        evs = []
        for e, f in zip(reg.E, reg.f):
            if not np.any(e):
                continue
            def ev(t, z, e=e.copy(), f=float(f)):
                return e @ z - f
            ev.terminal = True
            ev.direction = -1
            evs.append(ev)
        return evs

    events = [make_events(r) for r in regions]
    scale = [1.0 + np.linalg.norm(r.E, axis=1) for r in regions]
    t, z, q = 0.0, np.array(z0, dtype=float), q0
    ts, zs, tsw = [], [], []
    nseg = nfev = 0
    while t < T:
        sol = solve_ivp(fields[q], (t, T), z, method="RK45", rtol=RTOL,
                        atol=ATOL, events=events[q])
        nseg += 1
        nfev += sol.nfev
        ts.append(sol.t)
        zs.append(sol.y)
        t, z = float(sol.t[-1]), sol.y[:, -1]
        if sol.status != 1:
            break
        nz = np.linalg.norm(z)
        nxt = [k for k, r in enumerate(regions) if k != q and np.all(
            r.E @ z - r.f >= -INSIDE_TOL * scale[k] * (1.0 + nz))]
        if not nxt:
            raise RuntimeError(f"bare loop: no region contains z at t={t}")
        q = nxt[0]
        tsw.append(t)
    return np.concatenate(ts), np.hstack(zs), tsw, nseg, nfev


# -- pieces of simulate() --------------------------------------------------------
def hybrid_inputs(asim, case, cert):
    """What simulate() hands to simulate_hybrid, built the same way through
    the façade's own per-pair fields (``_closed_loop``, private)."""
    n = asim.concrete.nstates
    u_sig = as_signal(case.ubar, asim.abstraction.ninputs, "ubar")
    w_sig = as_signal(case.disturbance, n, "disturbance", allow_state=True)
    tb = TrajectoryBound(cert)
    fields = [asim._closed_loop(p, u_sig, w_sig, tb) for p in asim.pairs]
    regions = closed_loop_regions(asim)
    S0 = float(asim.simulation_function(case.x1_0, case.x2_0,
                                        certificate=cert))
    z0 = np.concatenate([case.x1_0, case.x2_0, [S0]])
    q0 = asim.pairs.index(asim.active_pair(case.x1_0, case.x2_0))
    bps = np.union1d(u_sig.breakpoints, w_sig.breakpoints)
    return fields, regions, z0, q0, bps, u_sig, w_sig


def grouped_postprocessing(asim, cert, traj, ubar, dist):
    """Reference for (c): S, y_1, y_2 and ||offset_i + w|| with one numpy
    call per pair instead of one Python call per sample (u~_2 and w still
    per sample: they are opaque callables)."""
    n, m = asim.concrete.nstates, asim.P.shape[1]
    z, t = traj.states, traj.time
    x1, x2 = z[:n], z[n:n + m]
    modes = np.asarray(traj.modes)
    omega = np.vstack([x1 - asim.P @ x2, x2])
    Hs = ([np.asarray(asim.abstraction.C)] if asim.is_linear
          else list(asim.abstraction.Cs))
    k = asim.concrete.noutputs
    S = np.empty(t.size)
    y1, y2 = np.empty((k, t.size)), np.empty((k, t.size))
    u = np.array([ubar(tk) for tk in t]).T
    w = np.array([dist(tk, x1[:, s]) for s, tk in enumerate(t)]).T
    cn = np.empty(t.size)
    for q, (i, j) in enumerate(asim.pairs):
        idx = modes == q
        if not idx.any():
            continue
        S[idx] = storage(cert, (i, j), omega[:, idx])
        y1[:, idx] = asim.concrete.Cs[i] @ x1[:, idx]
        y2[:, idx] = Hs[j] @ x2[:, idx]
        cn[idx] = np.linalg.norm(asim.concrete.offsets[i][:, None]
                                 + w[:, idx], axis=0)
    return S, y1, y2, u, cn


# -- the benchmark ---------------------------------------------------------------
def run_simulation(case, asim, cert, repeat):
    fields, regions, z0, q0, bps, u_sig, w_sig = hybrid_inputs(asim, case,
                                                               cert)
    bfields = bare_fields(asim, cert, case.ubar, case.disturbance)
    T = float(case.T)

    assert asim.certificate is cert

    def full():
        # the documented call; asim.certificate is the lam=1 certificate and
        # the default rtol/atol are RTOL/ATOL
        return asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                             disturbance=case.disturbance)

    def hybrid_only():
        return simulate_hybrid(fields, regions, T, z0, breakpoints=bps,
                               mode_labels=asim.pairs, rtol=RTOL, atol=ATOL)

    traj0 = hybrid_only()

    res = interleaved({
        "bare": lambda: bare_loop(bfields, regions, T, z0, q0),
        "bare_asim_fields": lambda: bare_loop(fields, regions, T, z0, q0),
        "hybrid": hybrid_only,
        "response": lambda: ApproximateSimulationResponse(
            asim, cert, traj0, u_sig, w_sig),
        "grouped": lambda: grouped_postprocessing(asim, cert, traj0, u_sig,
                                                  w_sig),
        "traj_bound": lambda: TrajectoryBound(cert),
        "setup": lambda: hybrid_inputs(asim, case, cert),
        "simulate": full,
    }, repeat)
    tb_, (tsb, zsb, tswb, nsegb, nfevb) = res["bare"]
    nswb = len(tswb)
    tba, (_, zsba, _, _, _) = res["bare_asim_fields"]
    th, traj = res["hybrid"]
    tr, resp = res["response"]
    tg, (Sg, y1g, y2g, ug, cng) = res["grouped"]
    ttb, _ = res["traj_bound"]
    tsu, _ = res["setup"]
    ts, rs = res["simulate"]
    zf = rs.trajectory.states[:, -1]
    d_bare = float(np.max(np.abs(zf - zsb[:, -1])))
    d_bare_asim = float(np.max(np.abs(zsba[:, -1] - zsb[:, -1])))
    d_hyb = float(np.max(np.abs(traj.states[:, -1] - zf)))
    tsw = [sw.time for sw in rs.switches]
    d_sw = (float(np.max(np.abs(np.subtract(tsw, tswb))))
            if len(tsw) == len(tswb) and tsw else float("nan"))
    st = rs.trajectory.stats
    N = rs.time.size
    print(f"  (a) simulation, T={T:g}, rtol={RTOL:g}, atol={ATOL:g}")
    print(f"      bare solve_ivp loop      {ms(tb_)}   switches {nswb}  "
          f"segments {nsegb}  samples {tsb.size}  rhs {nfevb}")
    print(f"      bare loop, asim fields   {ms(tba)}   ratio to bare "
          f"{tba / tb_:5.2f}")
    print(f"      simulate_hybrid alone    {ms(th)}   ratio to bare "
          f"{th / tb_:5.2f}")
    print(f"      asim.simulate            {ms(ts)}   ratio to bare "
          f"{ts / tb_:5.2f}   switches {len(rs.switches)}  segments "
          f"{st['segments']}  samples {N}  rhs {st['rhs_evaluations']}  "
          f"status {rs.status}")
    print(f"      max|z_final simulate - bare|              {d_bare:.2e}")
    print(f"      max|z_final bare(asim fields) - bare|     {d_bare_asim:.2e}")
    print(f"      max|z_final simulate_hybrid - simulate|   {d_hyb:.2e}")
    print(f"      max|switch times simulate - bare|         {d_sw:.2e}  "
          f"(|z_final| = {np.max(np.abs(zf)):.3g})")
    print(f"  (c) post-processing ({N} samples)")
    print(f"      ApproximateSimulationResponse(...)  {ms(tr)}   "
          f"= {tr / th:5.2f} x simulate_hybrid alone, "
          f"{100 * tr / ts:4.1f}% of simulate "
          f"({tr / N * 1e6:.1f} us/sample)")
    print(f"      TrajectoryBound(cert) (verify)      {ms(ttb)}   "
          f"{100 * ttb / ts:4.1f}% of simulate")
    print(f"      setup (signals, fields, regions, S0){ms(tsu)}   "
          f"{100 * tsu / ts:4.1f}% of simulate (replica of the prelude, "
          "incl. TrajectoryBound)")
    rest = ts - th - tr - tsu
    print(f"      unaccounted (simulate - parts)      {ms(rest)}   "
          f"{100 * rest / ts:4.1f}% (difference of best-of times; noise)")
    ok = (np.allclose(Sg, resp.S, rtol=1e-12, atol=1e-12)
          and np.allclose(y1g, resp.y1) and np.allclose(y2g, resp.y2)
          and np.allclose(cng, resp.disturbance_norm))
    print(f"      same quantities grouped by pair     {ms(tg)}   "
          f"({tr / tg:5.1f}x faster, results equal: {ok})")
    return ts / tb_


def run_certify(asim, repeat):
    res = interleaved({
        "single": lambda: asim.certify(lam=1.0),
        "search": lambda: asim.certify(lam=None),
    }, repeat)
    t1, c1 = res["single"]
    t2, c2 = res["search"]
    kbest = next(k for k, (_, b) in enumerate(c2.search) if b == c2.bound)
    # the golden-section stage on (0, lam_max) starts at 0.382 lam_max
    c0 = (1.0 - (np.sqrt(5.0) - 1.0) / 2.0) * c2.lam_max
    nbis = next((k for k, (lv, _) in enumerate(c2.search)
                 if abs(lv - c0) <= 1e-12 * c2.lam_max), None)
    print("  (b) certification")
    print(f"      certify(lam=1.0)   {ms(t1)}   bound {c1.bound:.4g}")
    print(f"      certify(lam=None)  {ms(t2)}   lam {c2.lam:.4g}  bound "
          f"{c2.bound:.4g}  solves {len(c2.search)}  "
          f"ratio to one solve {t2 / t1:5.1f}  "
          f"({t2 / len(c2.search) * 1e3:.1f} ms/solve)")
    print(f"      best bound found at solve {kbest + 1} of {len(c2.search)}"
          f" (lam {c2.search[kbest][0]:.4g}); the golden-section stage "
          f"(solves {nbis + 1 if nbis else '?'}..{len(c2.search)}) "
          f"{'did not improve it' if nbis and kbest < nbis else 'improved it'}")


def _profile(label, fn, sorts, top=10):
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    for key in sorts:
        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats(key).print_stats(top)
        body = s.getvalue().strip().splitlines()
        keep = [ln for ln in body if ln.strip() and not
                ln.strip().startswith(("Ordered by", "List reduced"))]
        print(f"  profile: {label}, top {top} by {key}")
        print("\n".join("    " + ln for ln in keep))


def profile_once(case, asim, cert, top=10):
    _profile("one simulate call",
             lambda: asim.simulate(case.T, case.x1_0, case.x2_0, case.ubar,
                                   disturbance=case.disturbance,
                                   certificate=cert),
             ("cumulative", "tottime"), top)
    _profile("one certify(lam=1.0) call (restored afterwards)",
             lambda: asim.certify(lam=1.0), ("cumulative",), top)
    asim.certificate = cert


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=REPEAT)
    ap.add_argument("--profile", action="store_true",
                    help="cProfile one simulate call per case (top 10 "
                         "cumulative)")
    args = ap.parse_args(argv)
    print(f"python {sys.version.split()[0]}, best of {args.repeat}, "
          "interleaved")
    wall0 = time.perf_counter()
    for make in (cp.cases.case1, cp.cases.case2):
        case = make()
        asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                        K=case.K, L=case.L)
        print(f"{case.name}: pairs {asim.pairs}")
        run_certify(asim, args.repeat)
        cert = asim.certify(lam=1.0)
        run_simulation(case, asim, cert, args.repeat)
        if args.profile:
            profile_once(case, asim, cert)
    print(f"total {time.perf_counter() - wall0:.1f} s")


if __name__ == "__main__":
    main()
