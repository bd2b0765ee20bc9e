"""The ``client=`` of `certify` and `pwa_from_nonlinear` (issue 23, item
4): the per-pair and per-cell work on a Dask cluster gives the serial
run's results bit for bit; a bad client is refused by name.

The tests marked ``parallel`` need the 'parallel' extra (Dask) and run on
a ``LocalCluster(processes=True, n_workers=2, threads_per_worker=1)``:
two worker processes, so every chunk crosses a process boundary
(pickling, another interpreter's BLAS calls).
"""

import dataclasses
import os
import sys

import numpy as np
import pytest

import ctrl_pwa as cp
from ctrl_pwa.certification.proof import proof_parts, prove_part
from ctrl_pwa.cluster import chunk_bounds
from test_constraint_generation import strips_system


def _rows(rows):
    """Proof rows as comparable text (NaN lower bounds of exact checks
    compare unequal as floats)."""
    return [repr(r) for r in rows]


def _same_certificate(a, b):
    """Bit for bit: every stored number, the bound, the status and the
    proof rows (but the timings)."""
    assert a.pairs == b.pairs
    assert a.lam == b.lam and a.bound == b.bound and a.status == b.status
    assert a.lifted == b.lifted
    assert (a.balance is None) == (b.balance is None)
    assert a.balance is None or np.array_equal(a.balance, b.balance)
    for p in a.pairs:
        assert np.array_equal(a.M[p], b.M[p]), p
        assert a.m[p] == b.m[p], p
        assert np.array_equal(a.U[p], b.U[p]), p
        assert np.array_equal(a.W[p], b.W[p]), p
    assert a.repair.eps == b.repair.eps and a.repair.eta == b.repair.eta
    assert _rows(a.repair.report.rows) == _rows(b.repair.report.rows)


@pytest.fixture(scope="module")
def strips200():
    """200 pairs of the bench_scale generator (strips of x_0, n = 3)."""
    _, joints = strips_system(200, 3, seed=0)
    return joints


def test_bad_client_is_refused_by_name(strips200):
    joints = strips200[:3]
    for bad in ("tcp://127.0.0.1:8786", 4, object()):
        with pytest.raises(cp.PWATypeError, match="client"):
            cp.certify(joints, lam=0.1, client=bad)
    with pytest.raises(cp.PWATypeError, match="client must be a dask"):
        cp.pwa_from_nonlinear(lambda x, u: -x + u, [np.linspace(-1, 1, 3)],
                              u_range=([-1], [1]), client="localhost:8786")


def test_proof_in_parts_is_the_proof_row_for_row(strips200):
    cert = cp.certify(strips200[:60], lam=0.1)
    whole = cp.prove_certificate(cert, raise_on_failure=False, bounds=False)
    for chunks in (chunk_bounds(60, 1), chunk_bounds(60, 7)):
        rows, parts = proof_parts(cert, chunks)
        for q in parts:
            rows += prove_part(q, bounds=False)
        assert _rows(rows) == _rows(whole.rows)
    # and a tampered pair fails in its part exactly as in the whole proof
    p = cert.pairs[37]
    W = cert.W[p].copy()
    W[0, 0] = -1.0
    cert = dataclasses.replace(cert, W={**cert.W, p: W})   # immutable
    whole = cp.prove_certificate(cert, raise_on_failure=False, bounds=False)
    assert not whole.ok and whole.failures[0].pair == p
    rows, parts = proof_parts(cert, chunk_bounds(60, 4))
    for q in parts:
        rows += prove_part(q, bounds=False)
    assert _rows(rows) == _rows(whole.rows)


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed is not installed (optional "
        "extra 'parallel')")
    # the functions of this module travel by value: the workers cannot
    # import the test module by name
    cloudpickle = pytest.importorskip("cloudpickle")
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                  processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, \
            distributed.Client(cluster) as cl:
        yield cl


@pytest.mark.parallel
def test_workers_run_this_checkout(client):
    here = os.path.dirname(cp.__file__)
    files = client.run(lambda: __import__("ctrl_pwa").__file__)
    assert len(files) == 2
    assert all(os.path.dirname(f) == here for f in files.values())


@pytest.mark.parallel
def test_certify_on_a_cluster_is_the_serial_certificate(strips200, client):
    serial = cp.certify(strips200, lam=0.1)
    assert "constraint generation" in serial.status
    viadask = cp.certify(strips200, lam=0.1, client=client)
    _same_certificate(serial, viadask)
    # the monolithic path: the proof runs on the cluster
    few = strips200[:4]
    _same_certificate(cp.certify(few, lam=0.1, method="monolithic"),
                      cp.certify(few, lam=0.1, method="monolithic",
                                 client=client))


@pytest.mark.parallel
def test_constraint_generation_multipliers_on_a_cluster(strips200, client):
    # a small working set and batch: outside pairs fail (L3) without
    # multipliers, and their SDPs are solved on the workers
    from ctrl_pwa.certification.constraint_generation import \
        certify_constraint_generation
    opts = dict(lam=0.1, initial=[strips200[0].pair], batch=40,
                return_info=True)
    a, ia = certify_constraint_generation(strips200[:40], **opts)
    b, ib = certify_constraint_generation(strips200[:40], client=client,
                                          **opts)
    assert ia["multiplier_sdps"] > 0

    def rounds(info):
        return [{k: v for k, v in h.items() if k != "master_seconds"}
                for h in info["history"]]
    assert rounds(ia) == rounds(ib)
    for p in a.pairs:
        assert np.array_equal(a.W[p], b.W[p]) and np.array_equal(a.M[p],
                                                                 b.M[p])
    assert a.bound == b.bound


@pytest.mark.parallel
def test_balanced_constraint_generation_on_a_cluster(client):
    """Constraint generation in the balanced coordinates (issue 23, item
    5: 60 pairs in units spread by 1e6) on the cluster is the serial
    certificate, bit for bit, balance included."""
    from test_constraint_generation import _in_units
    _, joints = strips_system(60, 4, seed=4, spread=0.05)
    scaled = [_in_units(J, np.array([1.0, 1e3, 1e6, 1.0])) for J in joints]
    serial = cp.certify(scaled, lam=0.1)
    assert "constraint generation" in serial.status
    assert serial.balance is not None
    _same_certificate(serial, cp.certify(scaled, lam=0.1, client=client))


@pytest.mark.parallel
def test_closed_client_is_refused(strips200):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(processes=False, n_workers=1,
                            dashboard_address=None) as cl:
        pass
    with pytest.raises(cp.ModelError, match="client is"):
        cp.certify(strips200[:3], lam=0.1, client=cl)


def _arm(x, u):
    """A pendulum on a cart-like chain: nonlinear in x_0 and x_2."""
    return np.array([x[1], -np.sin(x[0]) + 0.2 * np.cos(x[2]) * u[0],
                     x[3], -np.sin(x[2] - x[0]) - 0.1 * x[3]])


def _same_model(a, b):
    """Bit for bit: the modes, the offsets, the bounds and every field of
    every cell's report."""
    assert a.nmodes == b.nmodes
    for k in range(a.nmodes):
        assert np.array_equal(a.A(k), b.A(k)) and np.array_equal(a.B(k),
                                                                 b.B(k))
    assert all(np.array_equal(x, y) for x, y in zip(a.offsets, b.offsets))
    assert np.array_equal(a.disturbance_bound, b.disturbance_bound)
    for ca, cb in zip(a.linearization, b.linearization):
        for f in dataclasses.fields(ca):
            x, y = getattr(ca, f.name), getattr(cb, f.name)
            if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
                assert np.array_equal(x, y), (ca.mode, f.name)
            else:
                assert x == y, (ca.mode, f.name)


@pytest.mark.parallel
def test_pwa_from_nonlinear_on_a_cluster_is_the_serial_model(client):
    edges = [np.linspace(-1.5, 1.5, 5), np.linspace(-1.0, 1.0, 4)]
    box = ([-1.5, -2, -1, -2], [1.5, 2, 1, 2])
    common = dict(coords=(0, 2), u_range=([-1], [1]), x_range=box,
                  bounded=True)
    sampled = cp.pwa_from_nonlinear(_arm, edges, samples=16, **common)
    _same_model(sampled, cp.pwa_from_nonlinear(_arm, edges, samples=16,
                                               client=client, **common))

    def hess(lo, hi):                 # a callable bound travels too
        return 2.0 + 0.0 * float(hi[0] - lo[0])
    rigorous = cp.pwa_from_nonlinear(_arm, edges, hessian_bound=hess,
                                     disturbance_rows="auto", **common)
    _same_model(rigorous, cp.pwa_from_nonlinear(
        _arm, edges, hessian_bound=hess, disturbance_rows="auto",
        client=client, **common))
    # the serial run's error, from the workers
    with pytest.raises(cp.LinearizationError, match=r"mode 5\b") as err:
        cp.pwa_from_nonlinear(lambda x, u: _bad(x, u), edges, samples=4,
                              client=client, **common)
    with pytest.raises(cp.LinearizationError) as serr:
        cp.pwa_from_nonlinear(lambda x, u: _bad(x, u), edges, samples=4,
                              **common)
    assert str(err.value) == str(serr.value)


def _bad(x, u):
    """NaN at the centre of cell (1, 2) (mode 5) of the grid above."""
    out = _arm(x, u)
    if -0.75 < x[0] < 0.0 and 0.33 < x[2] < 1.0:
        out[0] = np.nan
    return out


@pytest.mark.parallel
def test_pair_decay_rates_on_a_cluster_are_the_serial_rates(client):
    case = cp.cases.case2()
    asim = cp.ApproximateSimulation(case.concrete, case.abstraction,
                                    K=case.K, L=case.L)
    cert = asim.certify(lam=1.0)
    a = cp.pair_decay_rates(cert)
    b = cp.pair_decay_rates(cert, client=client)
    assert a.lam == b.lam and a.margin == b.margin
    assert all(np.array_equal(a.W[p], b.W[p]) for p in cert.pairs)
    with pytest.raises(cp.PWATypeError, match="client"):
        cp.pair_decay_rates(cert, client="tcp://127.0.0.1:8786")
