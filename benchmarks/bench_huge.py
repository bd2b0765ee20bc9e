"""The 10,000-mode rows of ``benchmarks/bench_scale.py --huge`` (issue
23, item 3): the two-link arm of `pwa_from_nonlinear` on a 100x100 grid
and 10,000 strips in R^8, end to end, with the CPU seconds of every
stage, the check of the simulation against every bound and, for the
strips, a check that one common quadratic Lyapunov function exists.

Not a test, and not run on its own: bench_scale.py's ``--huge`` runs
each instance in a child process (``--profile``: cProfile of the child;
``--huge-dump PREFIX``: every stage's output saved for comparing two
versions of the code).
"""

import time

import bench_scale as bs      # first: it pins the BLAS threads before numpy

import numpy as np  # noqa: E402


def rss_mb():
    """Peak RSS of this process, MB (resource.getrusage)."""
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _Stages:
    """CPU seconds (``time.process_time``) spent in named library calls,
    by wrapping them where their callers look them up; a call inside
    another timed call counts for both (the table says which nest)."""

    def __init__(self):
        self.cpu = {}

    def wrap(self, module, name, key):
        import functools
        f = getattr(module, name)

        @functools.wraps(f)
        def timed(*a, **k):
            c0 = time.process_time()
            try:
                return f(*a, **k)
            finally:
                self.cpu[key] = self.cpu.get(key, 0.0) + \
                    time.process_time() - c0
        setattr(module, name, timed)

    def block(self, key):
        stages = self

        class _Block:
            def __enter__(self):
                self.c0 = time.process_time()

            def __exit__(self, *exc):
                stages.cpu[key] = stages.cpu.get(key, 0.0) + \
                    time.process_time() - self.c0
        return _Block()


def _instrument():
    """Wrap the stages of the many-mode path: adjacency (of a list of
    regions, or read off a grid), pairs, matching, interface (gains),
    joints, certify's solve, the floating-point proof."""
    from ctrl_pwa.systems import pwa_checks as checks_mod
    from ctrl_pwa.geometry.adjacency import RegionAdjacency
    from ctrl_pwa.hierarchy.approx import facade as approx_mod
    from ctrl_pwa.hierarchy.approx import certified as certified_mod
    from ctrl_pwa.relation import matching_search as ms_mod
    from ctrl_pwa.certification import solve as solve_mod
    from ctrl_pwa.certification.constraint_generation import loop as cg_mod
    st = _Stages()
    st.wrap(checks_mod, "RegionAdjacency", "adjacency")
    st.wrap(RegionAdjacency, "from_grid", "adjacency")
    st.wrap(ms_mod, "admissible_pairs", "pairs")
    st.wrap(ms_mod, "solve_matching", "matching")
    st.wrap(approx_mod, "design_interface", "gains")
    st.wrap(approx_mod, "joint_systems", "joints")
    for mod in (certified_mod, solve_mod, cg_mod):
        st.wrap(mod, "prove_or_repair", "prove")
    return st


def _quintic_leg(qa, qb, T, t):
    """q, q', q'' of a rest-to-rest quintic from qa to qb in time T."""
    s = min(max(t / T, 0.0), 1.0)
    p = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    dp = (30 * s ** 2 - 60 * s ** 3 + 30 * s ** 4) / T
    ddp = (60 * s - 180 * s ** 2 + 120 * s ** 3) / T ** 2
    if t < 0 or t > T:
        dp = ddp = 0.0
    return qa + (qb - qa) * p, (qb - qa) * dp, (qb - qa) * ddp


def huge_arm(cells=100, legs=2, seed=5):
    """`pwa_from_nonlinear` of the two-link arm on a cells x cells grid
    (n = 4, cells**2 modes), certified with s_procedure=False (the
    feedback-linearising gains of `cases.two_link_arm` make every closed
    loop the same, so the LMIs are one group), and the PWA model simulated
    along a joint-space path across the grid and back (``legs`` quintic
    legs of 5 s), pushed by a sign-switching disturbance of the stated
    size."""
    import ctrl_pwa as cp
    st = _instrument()
    with st.block("grid"):
        arm = cp.cases.two_link_arm(cells=cells, q_start=(-0.95, 0.64),
                                    q_end=(0.95, 2.16))
    con = arm.concrete
    with st.block("asim"):
        asim = cp.ApproximateSimulation(con, arm.abstraction, P=arm.P,
                                        K=arm.K, L=arm.L)
    with st.block("certify"):
        cert = asim.certify(lam=arm.lam, ubar_sup=arm.ubar_sup,
                            x2_sup=arm.x2_sup, s_procedure=False)
    qa, qb = np.asarray(arm.q_start), np.asarray(arm.q_end)
    Tleg = 5.0
    kp2, kd2 = 16.0, 8.0          # the case's abstraction loop L

    def ubar(t):
        k = min(int(t // Tleg), legs - 1)
        a, b = (qa, qb) if k % 2 == 0 else (qb, qa)
        q, dq, ddq = _quintic_leg(a, b, Tleg, t - k * Tleg)
        return kp2 * q + kd2 * dq + ddq
    T = legs * Tleg + 1.0
    times = np.arange(0.0, T, 0.4)
    rng = np.random.default_rng(seed)
    vals = np.zeros((times.size, 4))
    vals[:, 2:] = rng.choice([-1.0, 1.0], size=(times.size, 2)) * \
        arm.disturbance_bound / np.sqrt(2)
    with st.block("simulate"):
        resp = asim.simulate(T, arm.x1_0, arm.x2_0, ubar,
                             disturbance=(times, vals), max_switches=20000)
    return con, asim, cert, resp, st


def common_lyapunov_check(asim, lam, extremes=60):
    """Two cheap checks of one common quadratic Lyapunov function for the
    closed loops A_i + B_i K_i (the blocks of A'_p that differ by mode;
    the abstraction block F + G L is common):

    * sufficient: with M0 solving Abar' M0 + M0 Abar = -I for the mean
      closed loop Abar, the rate of V = x' M0 x in every mode,
      mu_i = lambda_max(M0^-1/2 (A_i' M0 + M0 A_i) M0^-1/2); max mu_i <=
      -lam means M = blkdiag(s M0, M_abs) (s large enough for (L1), U = W
      = 0) satisfies every (L3) of the certificate: feasible by
      construction;
    * necessary (without the S-procedure): a common M for A_a and A_c
      holds for (A_a + A_c) / 2, which must then be Hurwitz; the largest
      spectral abscissa of the midpoints of the ``extremes`` modes
      farthest from Abar.  (On strips, whose cells share their normal,
      the S-procedure relaxes only one direction, so this is the
      obstruction in practice, not a proof.)

    Returns ``(max_mu, max_midpoint_abscissa)``."""
    import scipy.linalg as sla
    n = asim.concrete.nstates
    A1 = np.array([asim.joint(*p).A_prime[:n, :n] for p in asim.pairs])
    Abar = A1.mean(axis=0)
    M0 = sla.solve_continuous_lyapunov(Abar.T, -np.eye(n))
    w, V = np.linalg.eigh(M0)
    Mh = (V * w ** -0.5) @ V.T
    S = Mh @ (np.swapaxes(A1, 1, 2) @ M0 + M0 @ A1) @ Mh
    mu = float(np.linalg.eigvalsh(0.5 * (S + np.swapaxes(S, 1, 2)))
               .max(axis=1).max())
    dev = np.linalg.norm(A1 - Abar, axis=(1, 2))
    ext = np.argsort(dev)[-extremes:]
    mid = max(float(np.linalg.eigvals(0.5 * (A1[a] + A1[c])).real.max())
              for a in ext for c in ext)
    return mu, mid


#: The 10,000-strip instance: Q_i = Q_0 + HUGE_QSPREAD N(0, 1) (see
#: matched_modes) and lam = bs.LAM; with bench_scale's default (independent
#: Q_i) the modes share no quadratic Lyapunov function (midpoints of
#: extreme modes are unstable, measured +0.027).
HUGE_QSPREAD = 0.2


def huge_strips(nmodes=10000, n=8, seed=0, qspread=HUGE_QSPREAD,
                lam=bs.LAM):
    """``nmodes`` random matched strips in R^n (the generator of
    tests/matched_modes.py, P given, Q_i = Q_0 + qspread N(0, 1)),
    certified by constraint generation at ``lam``, and simulated along
    x_0 across the strips and back.  Prints the common-Lyapunov check
    (`common_lyapunov_check`) to stderr."""
    import control as ct
    import ctrl_pwa as cp
    from matched_modes import matched_modes
    st = _instrument()
    with st.block("grid"):
        modes, P, F = matched_modes(nmodes, n, seed, 0.1, 2,
                                    qspread=qspread)
        regs = bs.regions(nmodes, n, "strips")
        absys = ct.ss(F, np.eye(2), np.eye(2), 0)
    with st.block("construct"):
        con = cp.PWASystem(modes, regs, disturbance_bound=0.1)
    with st.block("asim"):
        asim = cp.ApproximateSimulation(con, absys, P=P)
    with st.block("check"):
        mu, mid = common_lyapunov_check(asim, lam)
    st.check = dict(max_mu=mu, max_midpoint=mid, lam=lam, qspread=qspread)
    with st.block("certify"):
        cert = asim.certify(lam=lam, method="constraint_generation")
    P = asim.P
    d = np.linalg.pinv(P)[:, 0]
    d /= np.linalg.norm(d)
    x2_0 = -2.9 * d / np.linalg.norm(P[0])

    def ubar(t):
        return 20.0 * d * np.cos(0.5 * t)
    with st.block("simulate"):
        resp = asim.simulate(12.0, P @ x2_0, x2_0, ubar, outside="stop",
                             max_switches=50000)
    return con, asim, cert, resp, st


def huge_dump(path, con, asim, cert, resp):
    """Save the outputs of every stage of a --huge run (the model, the
    pairs, P and gains, the joint systems, the certificate, the run) to
    ``path`` (.npz), so that two versions of the code can be compared
    array by array (``np.array_equal``)."""
    pairs = list(asim.pairs)
    js = [asim.joint(*p) for p in pairs]
    lins = getattr(con, "linearization", None)
    out = dict(
        As=np.array([con.A(i) for i in range(con.nmodes)]),
        Bs=np.array([con.B(i) for i in range(con.nmodes)]),
        Cs=np.array([con.C(i) for i in range(con.nmodes)]),
        offsets=np.array([np.asarray(c, float) for c in con.offsets]),
        dbound=np.asarray(con.disturbance_bound, float),
        facets=np.array(sorted(tuple(f) for f in con.adjacency.facets)
                        if con.adjacency.facets is not None else []),
        neighbors=np.array([len(con.neighbors(i))
                            for i in range(con.nmodes)]),
        pairs=np.array(pairs), P=asim.P,
        K=np.array([np.asarray(k, float) for k in asim.K]),
        joint_A=np.array([J.A_prime for J in js]),
        joint_B1=np.array([J.B1 for J in js]),
        joint_B2=np.array([J.B2 for J in js]),
        joint_c=np.array([J.c_bound for J in js]),
        cert_M=np.array([np.asarray(cert.M[p], float) for p in cert.pairs]),
        cert_m=np.array([cert.m[p] for p in cert.pairs]),
        cert_bound=np.array(cert.bound),
        time=resp.time, states=resp.states,
        active=np.asarray(resp.active_pairs),
        error=resp.error_norm,
        **{f"bound_{k}": resp.bound(k, kappa=1.0)
           for k in ("trajectory", "corrected", "paper")})
    if lins is not None:
        out["lin_error"] = np.array([c.error_bound for c in lins.cells])
    np.savez_compressed(path, **out)


def child_huge(which, profile=False, dump=None):
    import ctrl_pwa  # noqa: F401  (import time is not a stage)
    prof = None
    if profile:
        import cProfile
        prof = cProfile.Profile()
        prof.enable()
    c0 = time.process_time()
    con, asim, cert, resp, st = (huge_arm() if which == "arm"
                                 else huge_strips())
    total = time.process_time() - c0
    if dump:
        huge_dump(dump, con, asim, cert, resp)
    if prof is not None:
        prof.disable()
        import io
        import pstats
        buf = io.StringIO()
        ps = pstats.Stats(prof, stream=buf)
        ps.sort_stats("cumulative").print_stats(40)
        ps.sort_stats("tottime").print_stats(25)
        sys.stderr.write(buf.getvalue())
    switches = int(np.count_nonzero(np.diff(resp.active_pairs[:, 0]) != 0))
    e = resp.error_norm
    holds = {k: bool(np.all(e <= resp.bound(k, kappa=1.0) * (1 + 1e-9)))
             for k in ("trajectory", "corrected", "paper")}
    return dict(which=which, modes=con.nmodes, n=con.nstates,
                pairs=len(asim.pairs), cpu=st.cpu, total=total,
                switches=switches, status=str(resp.status),
                max_e=float(e.max()),
                bounds={k: float(resp.bound(k, kappa=1.0).max())
                        for k in holds},
                holds=holds, verified=bool(cert.verify().ok),
                groups=getattr(cert, "meta_groups", None),
                check=getattr(st, "check", None), rss_mb=rss_mb())


HUGE_STAGES = ("grid", "construct", "adjacency", "asim", "pairs", "matching",
               "gains", "joints", "check", "certify", "prove", "simulate")


def print_huge(r):
    print(f"{r['which']:<7}{r['modes']:>7} modes, n = {r['n']}, "
          f"{r['pairs']} pairs: {r['total']:.1f} s CPU end to end, "
          f"peak RSS {r['rss_mb']:.0f} MB")
    print("  CPU s: " + ", ".join(f"{k} {r['cpu'][k]:.2f}"
                                  for k in HUGE_STAGES if k in r['cpu']))
    print(f"  simulate: {r['switches']} switches, status {r['status']}, "
          f"max ||e|| {r['max_e']:.4g}; " + ", ".join(
              f"{k} {r['bounds'][k]:.4g} ({'holds' if r['holds'][k] else 'VIOLATED'})"
              for k in r["bounds"])
          + f"; verified {r['verified']}"
          + (f", {r['groups']} LMI group(s)" if r["groups"] else ""))
    c = r.get("check")
    if c:
        print(f"  common Lyapunov check (qspread {c['qspread']:g}, lam "
              f"{c['lam']:g}): max rate of x'M0x over the modes "
              f"{c['max_mu']:.4f} ({'<=' if c['max_mu'] <= -c['lam'] else '>'}"
              f" -lam: {'feasible by construction' if c['max_mu'] <= -c['lam'] else 'not shown feasible'}); "
              f"largest abscissa of midpoints of extreme modes "
              f"{c['max_midpoint']:.4f}")
