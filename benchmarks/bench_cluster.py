"""Benchmark: ``certify(client=...)`` and ``pwa_from_nonlinear(client=...)``
on a Dask LocalCluster against the serial run (issue 23, item 4).

Not a test.  Run from the repository root::

    python benchmarks/bench_cluster.py                    # 1000x20 strips
    python benchmarks/bench_cluster.py --sizes 200x12,1000x20 --workers 2
    python benchmarks/bench_cluster.py --sizes 10000x8 --no-nonlinear

For each (modes, n) of bench_scale's generator (strips of x_0, P given,
LQR gains, ``lam=0.1``) it prints:

* ``build``: ``ApproximateSimulation`` (not distributed);
* ``serial``: ``certify(joints, lam=0.1)`` in this process;
* ``cluster``: the same call with ``client=`` a
  ``LocalCluster(processes=True, n_workers=W, threads_per_worker=1)``
  whose workers have imported ctrl_pwa already (``warm-up``: that import,
  paid once per worker, is printed separately);
* ``ratio``: cluster / serial (> 1: slower on the cluster);
* ``same``: whether the two certificates are equal bit for bit (M, m, U,
  W, lambda, bound, status, the proof rows);
* the sizes that travel (pickled bytes): one pair's data for the
  screens (sent once), one pair's share of a proof part, what one round
  sends per chunk (M, m) and gets back per pair, and the working set and
  rounds of constraint generation, from which docs/scale.md estimates a
  100,000-mode model.

and for ``pwa_from_nonlinear`` of the two-link arm (sampled bounds) on a
``--grid`` the same serial / cluster / ratio / same columns.

On a machine with fewer free cores than workers no speed-up is to be
expected: the workers and this process share the cores, and every chunk
is pickled and sent.
"""

import argparse
import os
import pickle
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, "tests"))
# the worker processes import the same checkout
os.environ["PYTHONPATH"] = os.pathsep.join(
    [ROOT] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
              if p])

import numpy as np  # noqa: E402

LAM = 0.1


def _same(a, b):
    if a.pairs != b.pairs or a.lam != b.lam or a.bound != b.bound \
            or a.status != b.status:
        return False
    for p in a.pairs:
        if not (np.array_equal(a.M[p], b.M[p]) and a.m[p] == b.m[p]
                and np.array_equal(a.U[p], b.U[p])
                and np.array_equal(a.W[p], b.W[p])):
            return False
    return [repr(r) for r in a.repair.report.rows] == \
        [repr(r) for r in b.repair.report.rows]


def _sizes(joints, cert, info):
    """Pickled sizes (bytes) of what travels, per pair and per round."""
    import cloudpickle
    from ctrl_pwa.certification.constraint_generation.packing import PairData
    from ctrl_pwa.certification.proof import proof_parts
    k = min(50, len(joints))
    form = info["form"]
    pds = [PairData(J, LAM, form, cert.margin, 1.0, 1.0) for J in joints[:k]]
    pair_bytes = len(pickle.dumps(pds)) / k
    _, parts = proof_parts(cert, [(0, k)])
    proof_bytes = len(cloudpickle.dumps(parts[0])) / k
    p0 = cert.pairs[0]
    M, m = cert.M[p0], cert.m[p0]
    Mb = np.zeros((M.shape[0] + 1,) * 2)
    round_send = len(pickle.dumps((Mb, M, m, LAM, True, 1e-6)))
    round_back = 3 * 8                     # l1, l3, term per pair
    return dict(pair_bytes=pair_bytes, proof_bytes=proof_bytes,
                round_send=round_send, round_back=round_back,
                working=len(info["working_set"]), rounds=info["rounds"])


def _worker_cpu(client):
    """The CPU seconds the worker processes have used so far."""
    return sum(client.run(time.process_time).values())


def bench_certify(nmodes, n, client, workers):
    import bench_scale as bs
    import ctrl_pwa as cp
    from ctrl_pwa.certification.constraint_generation import \
        certify_constraint_generation
    t0 = time.perf_counter()
    _, asim, _, _ = bs._build(nmodes, n, "strips")
    joints = [asim.joint(*p) for p in asim.pairs]
    t_build = time.perf_counter() - t0
    t0, c0 = time.perf_counter(), time.process_time()
    serial = cp.certify(joints, lam=LAM)
    t_serial = time.perf_counter() - t0
    cpu_serial = time.process_time() - c0
    w0 = _worker_cpu(client)
    t0, c0 = time.perf_counter(), time.process_time()
    viadask = cp.certify(joints, lam=LAM, client=client)
    t_dask = time.perf_counter() - t0
    cpu_master = time.process_time() - c0
    cpu_workers = _worker_cpu(client) - w0
    same = _same(serial, viadask)
    # the working set and rounds of the same run (info is not kept by
    # certify): one more serial constraint-generation call
    _, info = certify_constraint_generation(joints, LAM, return_info=True)
    sz = _sizes(joints, serial, info)
    print(f"{nmodes}x{n}: {len(joints)} pairs, build {t_build:.1f} s, "
          f"serial {t_serial:.2f} s, cluster ({workers} workers) "
          f"{t_dask:.2f} s, ratio {t_dask / t_serial:.2f}, same {same}",
          flush=True)
    print(f"    CPU: serial {cpu_serial:.1f} s; cluster run: this process "
          f"{cpu_master:.1f} s + workers {cpu_workers:.1f} s (wall times "
          "on a shared machine also reflect how many processes compete "
          "for its cores)", flush=True)
    print(f"    travels: {sz['pair_bytes']:.0f} B per pair once (screens), "
          f"{sz['proof_bytes']:.0f} B per pair per proof, "
          f"{sz['round_send']} B per chunk and {sz['round_back']} B per "
          f"pair each round; {sz['rounds']} rounds, working set "
          f"{sz['working']} of {len(joints)}", flush=True)
    return dict(nmodes=nmodes, n=n, serial=t_serial, cluster=t_dask,
                same=same, **sz)


def arm(x, u):
    """A two-link arm (unit masses and lengths, gravity, viscous friction)."""
    q1, q2, w1, w2 = x
    c2, s2 = np.cos(q2), np.sin(q2)
    Mq = np.array([[3.0 + 2.0 * c2, 1.0 + c2], [1.0 + c2, 1.0]])
    h = np.array([-s2 * (2 * w1 * w2 + w2 ** 2), s2 * w1 ** 2])
    g = np.array([2.0 * np.cos(q1) + np.cos(q1 + q2), np.cos(q1 + q2)])
    acc = np.linalg.solve(Mq, np.asarray(u) - h - g - 0.1 * np.array([w1, w2]))
    return np.array([w1, w2, acc[0], acc[1]])


def bench_nonlinear(grid, client, workers):
    import ctrl_pwa as cp
    edges = [np.linspace(-np.pi / 2, np.pi / 2, grid + 1),
             np.linspace(0.2, np.pi - 0.2, grid + 1)]
    opts = dict(coords=(0, 1), u_range=([-5, -5], [5, 5]),
                x_range=([-2, 0, -1, -1], [2, np.pi, 1, 1]), bounded=True,
                samples=32)
    t0 = time.perf_counter()
    a = cp.pwa_from_nonlinear(arm, edges, **opts)
    t_serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    b = cp.pwa_from_nonlinear(arm, edges, client=client, **opts)
    t_dask = time.perf_counter() - t0
    same = all(np.array_equal(a.A(k), b.A(k)) and np.array_equal(a.B(k),
                                                                 b.B(k))
               for k in range(a.nmodes)) and \
        np.array_equal(a.disturbance_bound, b.disturbance_bound)
    print(f"pwa_from_nonlinear arm {grid}x{grid}: {a.nmodes} cells, serial "
          f"{t_serial:.2f} s, cluster ({workers} workers) {t_dask:.2f} s, "
          f"ratio {t_dask / t_serial:.2f}, same {same}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000x20")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--grid", type=int, default=30)
    ap.add_argument("--no-nonlinear", action="store_true")
    args = ap.parse_args(argv)
    from distributed import Client, LocalCluster
    import cloudpickle
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    with LocalCluster(n_workers=args.workers, threads_per_worker=1,
                      processes=True, dashboard_address=None,
                      silence_logs=40) as cluster, Client(cluster) as client:
        t0 = time.perf_counter()
        files = client.run(lambda: __import__(
            "ctrl_pwa.certification.constraint_generation").__file__)
        print(f"warm-up: the workers imported {set(files.values())} in "
              f"{time.perf_counter() - t0:.1f} s", flush=True)
        for size in args.sizes.split(","):
            nm, n = (int(v) for v in size.split("x"))
            bench_certify(nm, n, client, args.workers)
        if not args.no_nonlinear:
            bench_nonlinear(args.grid, client, args.workers)


if __name__ == "__main__":
    main()
